"""The EEGMMIDB loader: the real files where present, and every bad input on synthetic EDFs."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mne")
pytest.importorskip("edfio")

from humanlike.eeg import (  # noqa: E402
    ChannelSetError,
    EEGFileError,
    MissingAnnotationsError,
    MissingClassesError,
    SamplingRateError,
    TruncatedFileError,
    find_runs,
    load_run,
    load_runs,
)
from humanlike.eeg.runs import CHANNELS, run_task  # noqa: E402
from humanlike.eeg.synthetic import synthetic_run, write_edf  # noqa: E402
from humanlike.exceptions import HumanlikeError, InvalidInputError  # noqa: E402

EEG = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "eegmmidb"
needs_data = pytest.mark.skipif(
    not (EEG / "S001" / "S001R04.edf").exists(), reason="needs ../shared/data/eegmmidb (S001)"
)


@needs_data
def test_real_run_4_layout_and_checksum():
    path = EEG / "S001" / "S001R04.edf"
    sums = dict(
        reversed(line.split()) for line in (EEG / "S001" / "SHA256SUMS").read_text().splitlines()
    )
    assert hashlib.sha256(path.read_bytes()).hexdigest() == sums["S001R04.edf"]
    r = load_run(path)
    assert (r.subject, r.run, r.task.name) == (1, 4, "imagined_left_right")
    assert r.data.shape == (64, 20000) and r.sfreq == 160.0 and r.ch_names == CHANNELS
    on, du, lab = r.trials()
    assert len(on) == 15 and set(lab.tolist()) == {0, 1}
    assert lab[0] == 1 and on[0] == pytest.approx(4.2) and du[0] == pytest.approx(4.1)
    assert 1e-6 < r.data.std() < 1e-3  # volts


@needs_data
def test_real_folder_any_runs_and_missing_run_message():
    files = find_runs(EEG, runs=[4, 8, 12])
    assert [f.name for f in files] == ["S001R04.edf", "S001R08.edf", "S001R12.edf"]
    assert len(find_runs(EEG)) == 12  # runs 3-14 of S001
    with pytest.raises(EEGFileError, match=r"expected S001/S001R02\.edf, not found"):
        find_runs(EEG, runs=[2])
    with pytest.raises(EEGFileError, match=r"expected S002/S002R04\.edf, not found"):
        load_runs(EEG, subjects=[2], runs=[4])


@pytest.fixture(scope="module")
def short_run():
    return synthetic_run(4, duration=20.0)


def test_synthetic_edf_round_trip(tmp_path, short_run):
    p = write_edf(short_run, tmp_path / "S001" / "S001R04.edf")
    r = load_run(p)
    assert r.codes == short_run.codes
    np.testing.assert_allclose(r.onsets, short_run.onsets, atol=1e-6)
    np.testing.assert_allclose(r.data, short_run.data, atol=1e-8)
    assert [f.name for f in find_runs(tmp_path)] == ["S001R04.edf"]


def test_other_sampling_rate(tmp_path):
    run = synthetic_run(4, duration=20.0, sfreq=128.0)
    p = write_edf(run, tmp_path / "S001R04.edf")
    with pytest.raises(SamplingRateError) as e:
        load_run(p)
    assert str(e.value) == f"{p}: expected a sampling rate of 160 Hz, got 128 Hz"


def test_other_channel_set(tmp_path, short_run):
    p = write_edf(short_run, tmp_path / "S001R04.edf", ch_names=CHANNELS[:63])
    with pytest.raises(ChannelSetError, match=r"S001R04\.edf: expected the 64 EEGMMIDB channels"):
        load_run(p)
    names = ("Cz",) + CHANNELS[1:]
    p2 = write_edf(short_run, tmp_path / "S001R08.edf", ch_names=names)
    with pytest.raises(ChannelSetError, match=r"missing \['Fc5\.'\], extra \['Cz'\]"):
        load_run(p2)


def test_missing_annotations(tmp_path, short_run):
    p = write_edf(short_run, tmp_path / "S001R04.edf", annotations=False)
    with pytest.raises(MissingAnnotationsError) as e:
        load_run(p)
    assert str(e.value) == f"{p}: expected T0/T1/T2 event annotations, got none"


def test_run_without_both_classes(tmp_path, short_run):
    codes = tuple("T1" if c == "T2" else c for c in short_run.codes)
    p = write_edf(short_run, tmp_path / "S001R12.edf", codes=codes)
    with pytest.raises(MissingClassesError) as e:
        load_run(p)
    assert str(e.value) == (
        f"{p}: expected both classes of run 12 (imagined_left_right: T1 left, T2 right), got no "
        "T2 event"
    )


def test_truncated_file(tmp_path, short_run):
    p = write_edf(short_run, tmp_path / "S001R04.edf")
    data = p.read_bytes()
    p.write_bytes(data[: len(data) - 1000])
    with pytest.raises(TruncatedFileError, match=r"S001R04\.edf: truncated: expected \d+ bytes"):
        load_run(p)
    p.write_bytes(data[:100])
    with pytest.raises(TruncatedFileError, match="expected an EDF header of at least 256 bytes"):
        load_run(p)


def test_names_and_runs_refused(tmp_path):
    with pytest.raises(EEGFileError, match="expected an EEGMMIDB file name like S001R04.edf"):
        load_run(tmp_path / "recording.edf")
    with pytest.raises(EEGFileError, match="expected an EDF file, found none"):
        load_run(tmp_path / "S001R04.edf")
    with pytest.raises(InvalidInputError, match="task run 3-14"):
        load_run(tmp_path / "S001R01.edf")
    with pytest.raises(EEGFileError, match="found no folder"):
        find_runs(tmp_path / "absent")
    assert issubclass(EEGFileError, HumanlikeError)
    assert run_task(8).classes == ("left", "right") and run_task(6).classes == ("fists", "feet")


def _header_edit(path: Path, field: int, signal: int, text: bytes) -> None:
    """Overwrite one 8-byte field of signal ``signal``'s header (field offset in bytes per
    signal: 104 physical minimum, 112 physical maximum, 120 digital minimum, 128 maximum).
    """
    b = bytearray(path.read_bytes())
    ns = int(b[252:256])
    at = 256 + field * ns + 8 * signal
    b[at : at + 8] = text.ljust(8)
    path.write_bytes(bytes(b))


@pytest.mark.parametrize(
    ("field", "text", "got"),
    [
        (128, b"-32767", "digital -32767..-32767 and physical -66.8832..57.2993"),  # was read
        (120, b"40000", "digital 40000..32767 and physical -66.8832..57.2993"),  # as ~0.5 V
        (112, b"-66.8832", "digital -32767..32767 and physical -66.8832..-66.8832"),  # as flat
    ],
)
def test_header_with_a_signal_that_cannot_be_scaled(tmp_path, short_run, field, text, got):
    """A damaged digital or physical range of one signal: MNE read such a file without a word
    (samples of about 0.5 V, or a flat channel); now it is refused, naming the signal.
    """
    p = write_edf(short_run, tmp_path / "S001R04.edf")
    _header_edit(p, field, 0, text)
    with pytest.raises(EEGFileError) as e:
        load_run(p)
    assert str(e.value) == (
        f"{p}: expected each signal's digital maximum above its minimum and its physical "
        f"minimum and maximum apart (the EDF header), got signal 1 ('Fc5.') with {got}; the "
        "header is damaged"
    )


def test_header_with_a_damaged_number_of_records_or_range(tmp_path, short_run):
    p = write_edf(short_run, tmp_path / "S001R04.edf")
    data = bytearray(p.read_bytes())
    data[236:244] = b"-5      "  # was read as if it were -1 (unknown)
    p.write_bytes(bytes(data))
    with pytest.raises(EEGFileError) as e:
        load_run(p)
    assert str(e.value) == (
        f"{p}: expected an EDF header with a number of data records >= 0 (or -1, unknown), got "
        "-5; the header is damaged"
    )
    p = write_edf(short_run, tmp_path / "S001R08.edf")
    _header_edit(p, 104, 2, b"abc")
    ns = int(p.read_bytes()[252:256])
    with pytest.raises(EEGFileError) as e:
        load_run(p)
    assert str(e.value) == (
        f"{p}: expected an EDF header with a number as physical minimum at byte "
        f"{256 + 104 * ns + 16}, got 'abc'"
    )
