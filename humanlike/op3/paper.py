"""The OP3 paper's numbers (SPEC.md section 2), each written once.

Everything here is quoted from the paper: its camera and head posture, its data set and training
set-up, its architecture (as SPEC.md reads the paper's tables), the parameter counts it prints and
its results (Tables 7 and 8). The modules that implement the paper take their defaults from here,
and the report sets our runs beside :data:`PAPER_TABLES`. Choices of ours (learning rate, dropout
probability, brightness and rotation amplitudes, oversampling bins) are not here: they stay with
the settings they belong to and say "ours" in their docstrings.

No imports: :func:`humanlike.load_robot` (``"op3"``) reads the head posture from here without
loading torch.
"""

from __future__ import annotations

__all__ = [
    "HEAD_PAN",
    "HEAD_TILT",
    "PAPER_RESOLUTION",
    "PAPER_INPUT",
    "PAPER_N_IMAGES",
    "PAPER_VAL_FRACTION",
    "PAPER_LABEL_NOISE",
    "PAPER_BATCH_SIZE",
    "PAPER_EPOCHS",
    "PAPER_MAPS",
    "PAPER_KERNELS",
    "PAPER_LSTM_HIDDEN",
    "PAPER_DENSE",
    "PAPER_PARAMS",
    "PAPER_TABLES",
]

# The head during the demonstrations [rad].
HEAD_PAN = 0.0
HEAD_TILT = -0.95

# Head-camera images: height, width [px]; the models' input is (channels, height, width).
PAPER_RESOLUTION: tuple[int, int] = (360, 640)
PAPER_INPUT: tuple[int, int, int] = (3, *PAPER_RESOLUTION)

# Demonstrations and training.
PAPER_N_IMAGES = 5102  # recorded frames
PAPER_VAL_FRACTION = 0.2  # 80 % / 20 % train / validation
PAPER_LABEL_NOISE = 0.001  # "about 0.001" [rad], added to the training labels
PAPER_BATCH_SIZE = 8  # Adam, MSE loss
PAPER_EPOCHS = 20

# Architecture of Models 1-6 (Models 4-6 are 1-3 with an LSTM over the feature-map rows).
PAPER_MAPS: tuple[int, int, int, int] = (12, 24, 36, 48)  # feature maps of the 4 convolutions
PAPER_KERNELS: dict[int, tuple[tuple[int, int], ...]] = {  # (kh, kw) of the 4 convolutions
    1: ((5, 5), (5, 5), (5, 5), (5, 5)),
    2: ((3, 1), (1, 3), (3, 1), (1, 3)),
    3: ((5, 5), (3, 3), (5, 5), (3, 3)),
}
PAPER_LSTM_HIDDEN = 36  # LSTM units of Models 4-6
PAPER_DENSE: tuple[int, ...] = (100, 50, 30)  # hidden widths of the head (then the output, 1)

# Trainable parameters of Models 1-6 at PAPER_INPUT.
PAPER_PARAMS: dict[int, int] = {
    1: 233_331,
    2: 231_579,
    3: 220_275,
    4: 144_099,
    5: 86_859,
    6: 118_755,
}

# Tables 7 (roll) and 8 (pitch): train loss, val loss [rad^2], parameters, train s, test s
# (Titan X GPU).
PAPER_TABLES: dict[str, dict[int, tuple[float, float, int, float, float]]] = {
    "roll": {
        1: (0.0025, 0.0017, 233_331, 551.7941, 3.3505),
        2: (0.0033, 0.0027, 231_579, 550.3746, 3.0464),
        3: (0.0026, 0.0028, 220_275, 549.3001, 3.0322),
        4: (0.0011, 0.0011, 144_099, 552.8487, 3.1312),
        5: (0.0014, 0.0014, 86_859, 530.4032, 2.9666),
        6: (0.0011, 0.0012, 118_755, 550.7694, 3.0154),
    },
    "pitch": {
        1: (0.0067, 0.0048, 233_331, 408.0813, 3.1689),
        2: (0.0093, 0.0064, 231_579, 407.3395, 3.0765),
        3: (0.0054, 0.0050, 220_275, 404.1772, 3.1035),
        4: (0.0021, 0.0021, 144_099, 413.1547, 3.0936),
        5: (0.0052, 0.0052, 86_859, 405.6232, 2.9695),
        6: (0.0023, 0.0024, 118_755, 408.7509, 3.0060),
    },
}
