"""Malformed R2V floor-plan files (``heronav.layouts.r2v_parse``): a ``ValueError`` naming the
file, the line and what was expected. ``{wall}`` in a case is a good wall line."""

import pytest

from heronav.layouts import load_r2v_file
from heronav.layouts.r2v_parse import parse_r2v

# (file text, words the message must hold after the file name)
CASES = {
    "empty": ("", ["no 'wall' line"]),
    "blank_lines": ("\n \n\t\n", ["no 'wall' line"]),
    "no_wall": ("50\t40\t50\t80\tdoor\t1\t1\n", ["no 'wall' line"]),
    "five_fields": ("0\t0\t1\t1\twall\n", ["line 1:", "expected 7 tab-separated", "got 5"]),
    "eight_fields": ("{wall}\n0\t0\t1\t1\twall\t1\t1\t1\n", ["line 2:", "got 8"]),
    "one_field": ("wall\n", ["line 1:", "got 1"]),
    "space_separated": ("0 0 100 0 wall 1 1\n", ["line 1:", "tab-separated", "got 1"]),
    "comma_separated": ("0,0,100,0,wall,1,1\n", ["line 1:", "got 1"]),
    "word_coordinate": ("{wall}\n0\t0\tten\t0\twall\t1\t1\n", ["line 2:", "numeric pixel"]),
    "empty_coordinate": ("{wall}\n0\t\t1\t0\twall\t1\t1\n", ["line 2:", "numeric pixel"]),
    "nan_coordinate": ("{wall}\nnan\t0\t1\t0\twall\t1\t1\n", ["line 2:", "finite"]),
    "inf_coordinate": ("{wall}\n0\t-inf\t1\t0\twall\t1\t1\n", ["line 2:", "finite"]),
    "overflow_coordinate": ("{wall}\n0\t0\t1e400\t0\twall\t1\t1\n", ["line 2:", "finite"]),
    "unknown_category": ("{wall}\n0\t0\t1\t1\tsofa\t1\t1\n", ["line 2:", "'sofa'", "'wall'"]),
    "empty_category": ("{wall}\n0\t0\t1\t1\t\t1\t1\n", ["line 2:", "unknown category ''"]),
    "case_of_category": ("{wall}\n0\t0\t1\t1\tWall\t1\t1\n", ["line 2:", "'Wall'"]),
    "word_aux": ("{wall}\n0\t0\t1\t1\tdoor\tone\t1\n", ["line 2:", "integer aux"]),
    "nan_aux": ("{wall}\n0\t0\t1\t1\tdoor\tnan\t1\n", ["line 2:", "integer aux"]),
    "inf_aux": ("{wall}\n0\t0\t1\t1\tdoor\t1\tinf\n", ["line 2:", "integer aux", "'inf'"]),
    "overflow_aux": ("{wall}\n0\t0\t1\t1\tdoor\t1e400\t1\n", ["line 2:", "integer aux"]),
    "bad_line_after_blank": ("{wall}\n\n\n0\t0\t1\n", ["line 4:", "got 3"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_malformed_plan_names_file_line_and_format(case, r2v_plan, tmp_path):
    text, words = CASES[case]
    path = tmp_path / f"{case}.txt"
    path.write_text(text.format(wall=r2v_plan.splitlines()[0]))
    with pytest.raises(ValueError) as err:
        parse_r2v(path)
    msg = str(err.value)
    assert type(err.value) is ValueError and msg.startswith(f"{path}: "), msg
    for w in words:
        assert w in msg, (w, msg)
    # the layout loader reports the same
    with pytest.raises(ValueError) as err_load:
        load_r2v_file(path, px_per_m=25.0, furnish=False)
    assert str(err_load.value) == msg


@pytest.mark.parametrize(
    "data",
    [b"\xff\xfe\x00w\x00a\x00l\x00l", b"0\t0\t1\t1\tdoor\t\x80\t1\n"],
    ids=["utf16_line", "bad_byte_in_a_field"],
)
def test_a_file_that_is_not_text_names_itself(data, r2v_plan, tmp_path):
    path = tmp_path / "plan.txt"
    path.write_bytes(r2v_plan.encode() + b"\n" + data)
    with pytest.raises(ValueError, match=r"plan\.txt: not UTF-8 text \(byte \d+\)") as err:
        parse_r2v(path)
    assert str(err.value).startswith(str(path))


def test_a_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError) as err:
        parse_r2v(tmp_path / "none.txt")
    assert err.value.filename == str(tmp_path / "none.txt")


def test_the_plan_the_cases_spoil_loads_with_windows_line_ends(r2v_plan, tmp_path):
    path = tmp_path / "plan.txt"
    path.write_bytes(r2v_plan.replace("\n", "\r\n").encode())
    prims = parse_r2v(path)
    assert [p.category for p in prims].count("wall") == 5 and len(prims) == 8
    assert [p.line for p in prims] == list(range(1, 9))
    lay = load_r2v_file(path, px_per_m=25.0, furnish=False)
    assert lay.free_area_m2 > 2.0  # two rooms of about 1.2 x 3.2 m at 25 px/m


@pytest.mark.parametrize(
    ("lines", "px_per_m"),
    [
        ("0\t0\t1e7\t0\twall\t1\t1\n0\t0\t0\t1e7\twall\t1\t1\n", 50.0),  # 200 km
        ("0\t0\t100\t0\twall\t1\t1\n0\t0\t0\t100\twall\t1\t1\n", 0.4),  # a bad scale
        ("0\t0\t1\t0\twall\t1\t1\n5e4\t0\t5e4\t1\twall\t1\t1\n", 200.0),  # a stray wall
    ],
    ids=["huge_plan", "tiny_scale", "far_wall"],
)
def test_a_plan_of_huge_extent_is_refused_naming_the_file(lines, px_per_m, tmp_path):
    """The walls may span MAX_EXTENT_M a side (the shipped plans: 16 m at most); past it the
    plan is refused before a grid is made (200 km at 5 cm would be terabytes)."""
    from heronav.layouts.r2v import MAX_EXTENT_M

    path = tmp_path / "huge.txt"
    path.write_text(lines + "1\t1\t2\t1\tdoor\t1\t1\n")
    with pytest.raises(ValueError) as err:
        load_r2v_file(path, px_per_m=px_per_m, furnish=False)
    msg = str(err.value)
    assert type(err.value) is ValueError and msg.startswith(f"{path}: the walls span "), msg
    assert f"at {px_per_m:g} px/m, expected at most {MAX_EXTENT_M} m a side" in msg, msg


def test_a_plan_at_the_extent_limit_loads_and_one_past_it_is_refused(r2v_plan, tmp_path):
    from heronav.layouts.r2v import MAX_EXTENT_M

    path = tmp_path / "plan.txt"
    path.write_text(r2v_plan)  # walls 100 px a side
    lay = load_r2v_file(path, px_per_m=100 / MAX_EXTENT_M, furnish=False)
    assert lay.free_area_m2 > 0.9 * MAX_EXTENT_M**2
    with pytest.raises(ValueError, match=r"the walls span 200\.01 x 200\.01 m at 0\.499975 px/m"):
        load_r2v_file(path, px_per_m=100 / 200.01, furnish=False)
