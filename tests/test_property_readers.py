"""Property tests of the arm CSV reader (issue 11): a mutated file is parsed equal or refused.

Two families of mutations, drawn by hypothesis (bounded, derandomised, no example database):

* rewritings that keep the content (CRLF line ends, a byte-order mark, spaces around fields,
  blank and comment lines, the columns in another order, an extra column, the header in upper
  case, the numbers in another exact spelling): the file reads into a Demonstration *equal* to
  the original's, bit for bit;
* damage (bytes flipped, inserted or deleted, truncation, lines duplicated or swapped, fields
  blanked or replaced by any float or text): the file is either read into a valid
  Demonstration (finite, strictly increasing times, no more samples than lines) or refused
  with the reader's :class:`~humanlike.exceptions.DataFormatError`; no other exception.
"""

from __future__ import annotations

import warnings

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from humanlike.datasets import read_arm_csv
from humanlike.exceptions import DataFormatError

SETTINGS = settings(
    max_examples=100,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

COLUMNS = "t,shoulder_x,shoulder_y,shoulder_z,elbow_x,elbow_y,elbow_z,wrist_x,wrist_y,wrist_z"
N = 25


def _table() -> np.ndarray:
    t = np.arange(N) * 0.01
    a = 0.3 * np.sin(t * 3)
    S = np.zeros((N, 3))
    E = np.column_stack([0.05 * np.ones(N), 0.05 * np.cos(a), -0.3 * np.ones(N)])
    W = np.column_stack([0.3 * np.ones(N), 0.1 * np.sin(a), -0.35 * np.ones(N)])
    return np.column_stack([t, S, E, W])


TABLE = _table()
HEADER = COLUMNS.split(",")


def _text(table=TABLE, header=HEADER, fmt=repr) -> str:
    rows = [",".join(fmt(float(v)) for v in row) for row in table]
    return ",".join(header) + "\n" + "\n".join(rows) + "\n"


def _read(path, content: bytes):
    path.write_bytes(content)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # DroppedRowsWarning of the drop policy
        return read_arm_csv(path)


def _write(path, content: bytes):
    path.write_bytes(content)
    return path


def _arrays(d) -> list[np.ndarray]:
    return [d.t, d.shoulder, d.elbow, d.wrist]


# ------------------------------------------------------------------ rewritings: parsed equal
SPELLINGS = [repr, lambda v: f"{v:.17e}", lambda v: f"{v:+.17g}", lambda v: f"{v:.17E}"]


@st.composite
def rewritten(draw) -> bytes:
    order = draw(st.permutations(range(len(HEADER))))
    header = [HEADER[i] for i in order]
    if draw(st.booleans()):
        header = [h.upper() for h in header]
    table = TABLE[:, order]
    extra = draw(st.booleans())
    spell = draw(st.sampled_from(SPELLINGS))
    lines = _text(table, header, spell).splitlines()
    if extra:
        lines = [f"{line},{'note' if i == 0 else '7.5'}" for i, line in enumerate(lines)]
    sep = draw(st.sampled_from([",", ", ", " ,", " , "]))
    lines = [sep.join(line.split(",")) for line in lines]
    out: list[str] = []
    for i, line in enumerate(lines):
        if i and draw(st.integers(0, 9)) == 0:
            out.append(draw(st.sampled_from(["", "# a comment", "   "])))
        out.append(line)
    end = draw(st.sampled_from(["\n", "\r\n"]))
    text = end.join(out) + (end if draw(st.booleans()) else "")
    if draw(st.booleans()):
        text = "\ufeff" + text
    return text.encode()


@SETTINGS
@given(content=rewritten())
def test_a_rewritten_file_reads_equal(tmp_path, content):
    expected = _arrays(read_arm_csv(_write(tmp_path / "ref.csv", _text().encode())))
    got = _arrays(_read(tmp_path / "m.csv", content))
    for a, b in zip(got, expected, strict=True):
        np.testing.assert_array_equal(a, b)


# ------------------------------------------------------------------ damage: valid or refused
TOKENS = [b"nan", b"inf", b"-", b",", b"1e400", b"\n", b"#", b"0x1", b"1j", b"\x00", b"\xff"]


@st.composite
def damaged(draw) -> bytes:
    b = bytearray(_text().encode())
    header_end = len(COLUMNS) + 1
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.integers(0, 11))  # 6..11: a field, the commonest damage of a recording
        # mostly in the data rows (damage to the header is refused whole, and soon found)
        low = draw(st.sampled_from([0, header_end, header_end, header_end]))
        i = draw(st.integers(min(low, max(len(b) - 1, 0)), max(len(b) - 1, 0)))
        lines = bytes(b).split(b"\n")
        k = draw(st.integers(min(1, len(lines) - 1), len(lines) - 1))
        if op == 0 and b:
            b[i] = draw(st.integers(0, 255))
        elif op == 1:
            del b[i : i + draw(st.integers(1, 60))]
        elif op == 2:
            b[i:i] = draw(st.binary(min_size=1, max_size=8) | st.sampled_from(TOKENS))
        elif op == 3:
            del b[i:]
        elif op == 4:
            lines.insert(k, lines[k])
            b = bytearray(b"\n".join(lines))
        elif op == 5:
            j = draw(st.integers(0, len(lines) - 1))
            lines[j], lines[k] = lines[k], lines[j]
            b = bytearray(b"\n".join(lines))
        else:  # one field of a line blanked or replaced by any float or text
            fields = lines[k].split(b",")
            j = draw(st.integers(0, len(fields) - 1))
            value = draw(
                st.just("") | st.floats(allow_nan=True, allow_infinity=True).map(repr) | st.text()
            )
            fields[j] = value.encode("utf-8", "surrogatepass")
            lines[k] = b",".join(fields)
            b = bytearray(b"\n".join(lines))
    return bytes(b)


@SETTINGS
@given(content=damaged())
def test_a_damaged_file_is_read_valid_or_refused_with_the_readers_error(tmp_path, content):
    try:
        d = _read(tmp_path / "m.csv", content)
    except DataFormatError as exc:
        event(type(exc).__name__)
        return
    event("read")
    t, S, E, W = _arrays(d)
    assert 1 <= len(t) <= content.count(b"\n") + 1 and np.all(np.diff(t) > 0)
    for a in (t, S, E, W):
        assert a.dtype == np.float64 and np.all(np.isfinite(a))
    assert np.all(np.isfinite(d.features()))
