"""Malformed ETH/UCY annotation files (``heronav.predict.eth_ucy.read_annotations``): wrong
column counts, words, NaN, bad compression each give a ``ValueError`` naming the file and the
line. ``{good}`` in a case is three good lines."""

import gzip

import numpy as np
import pytest

from heronav.predict.eth_ucy import read_annotations

# (file text, words the message must hold after the file name)
CASES = {
    "empty": ("", ["no data lines", "frame ped x y"]),
    "blank_lines": ("\n\n  \n", ["no data lines"]),
    "three_columns": ("10\t1\t1.5\n", ["line 1:", "has 3 fields, expected 4"]),
    "five_columns": ("10\t1\t1.5\t2\t7\n", ["line 1:", "has 5 fields, expected 4"]),
    "one_column": ("10\n", ["line 1:", "has 1 fields"]),
    "ragged_line_4": ("{good}30\t1\t2\n", ["line 4:", "has 3 fields"]),
    "comma_separated": ("10,1,1.5,2\n", ["line 1:", "has 1 fields"]),
    "word": ("10\t1\tleft\t2\n", ["line 1:", "'left' is not a number"]),
    "nan_position": ("{good}30\t1\tnan\t2\n", ["line 4:", "'nan' is not finite"]),
    "nan_frame": ("NaN\t1\t1\t2\n", ["line 1:", "'NaN' is not finite"]),
    "inf_position": ("10\t1\t1\t-inf\n", ["line 1:", "'-inf' is not finite"]),
    "overflow": ("10\t1\t1e400\t2\n", ["line 1:", "'1e400' is not finite"]),
    "fractional_frame": ("10.5\t1\t1\t2\n", ["line 1:", "ids must be integers"]),
    "fractional_ped_line_2": ("10\t1\t1\t2\n10\t1.25\t1\t2\n", ["line 2:", "ids must be integers"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("gz", [False, True], ids=["txt", "gz"])
def test_a_malformed_file_names_file_and_line(case, gz, eth_text, tmp_path):
    text, words = CASES[case]
    text = text.format(good=eth_text)
    path = tmp_path / (f"{case}.txt.gz" if gz else f"{case}.txt")
    path.write_bytes(gzip.compress(text.encode()) if gz else text.encode())
    with pytest.raises(ValueError) as err:
        read_annotations(path)
    msg = str(err.value)
    assert type(err.value) is ValueError and msg.startswith(f"{path}: "), msg
    for w in words:
        assert w in msg, (w, msg)


@pytest.mark.parametrize(
    ("name", "data"),
    [
        ("not_gzip.txt.gz", b"10\t1\t1.5\t-2.25\n"),
        ("cut_gzip.txt.gz", gzip.compress(b"10\t1\t1.5\t-2.25\n" * 20)[:-9]),
        ("binary.txt", b"\xff\xfe1\x002\x00"),
        ("binary_in_gzip.txt.gz", gzip.compress(b"10\t1\t\xff\t2\n")),
    ],
)
def test_unreadable_bytes_name_the_file(name, data, tmp_path):
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(ValueError) as err:
        read_annotations(path)
    assert str(err.value).startswith(f"{path}: cannot read 'frame ped x y' text (")


def test_a_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_annotations(tmp_path / "none.txt")


def test_the_good_lines_read_as_rows(eth_text, tmp_path):
    path = tmp_path / "good.txt"
    path.write_text(eth_text)
    np.testing.assert_array_equal(
        read_annotations(path), [[10, 1, 1.5, -2.25], [10, 2, 3.0, 4.0], [20, 1, 1.75, -2.0]]
    )
