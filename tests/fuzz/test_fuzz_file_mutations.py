"""Hypothesis mutations of input files: random R2V lines, ``.npy`` arrays of any dtype and shape,
ProcTHOR houses with a value changed or dropped, cut JSON, random ETH/UCY lines, cut and flipped
checkpoints. Each loads as a valid result or is refused with a ``ValueError`` naming the file."""

import json
from datetime import timedelta
from typing import Any

import numpy as np
import pytest

from heronav.common.errors import FileFormatError
from heronav.layouts import NUM_CATEGORIES, load_procthor_file, load_semantic_map
from heronav.layouts.r2v_parse import KNOWN, parse_r2v
from heronav.policies.lookahead import load_checkpoint
from heronav.predict.eth_ucy import read_annotations

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

FUZZ = settings(
    max_examples=50,
    deadline=timedelta(seconds=10),  # a hang, not a slow machine
    derandomize=True,  # the same corpus on every run
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],  # one file, rewritten
)


def _one_line(msg: str) -> None:
    assert "\n" not in msg and len(msg) < 500, msg


R2V_FIELD = st.one_of(
    st.sampled_from(KNOWN),
    st.sampled_from(["nan", "inf", "-inf", "1e400", "", " ", "0x10", "1_0", "+3", "-0"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**20), 10**20).map(str),
    st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\t\n\r"), max_size=6),
)


@FUZZ
@given(
    lines=st.lists(st.lists(R2V_FIELD, max_size=9).map("\t".join), max_size=6),
    keep_plan=st.booleans(),
)
def test_random_r2v_lines_parse_to_finite_known_primitives_or_name_the_line(
    lines, keep_plan, r2v_plan, tmp_path
):
    path = tmp_path / "random.txt"
    path.write_text("\n".join(([r2v_plan] if keep_plan else []) + lines), encoding="utf-8")
    try:
        prims = parse_r2v(path)
    except ValueError as err:
        msg = str(err)
        assert type(err) is ValueError and msg.startswith(f"{path}: "), msg
        assert "line " in msg or "no 'wall' line" in msg, msg
        _one_line(msg)
        return
    assert any(p.category == "wall" for p in prims)
    for p in prims:
        assert p.category in KNOWN and np.isfinite([p.x0, p.y0, p.x1, p.y1]).all()
        assert isinstance(p.aux1, int) and isinstance(p.aux2, int)


NPY_DTYPES = st.one_of(
    hnp.integer_dtypes(),
    hnp.unsigned_integer_dtypes(),
    hnp.floating_dtypes(),
    hnp.boolean_dtypes(),
    hnp.complex_number_dtypes(),
)
NPY_SHAPES = st.one_of(
    hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=6),
    hnp.array_shapes(min_dims=2, max_dims=2, min_side=0, max_side=9),
    st.tuples(st.just(NUM_CATEGORIES), st.integers(0, 5), st.integers(0, 5)),
)


@FUZZ
@given(array=NPY_DTYPES.flatmap(lambda dt: hnp.arrays(dt, NPY_SHAPES)))
def test_random_npy_arrays_load_as_a_layout_or_name_the_file(array, tmp_path):
    path = tmp_path / "random.npy"
    np.save(path, array)
    try:
        lay = load_semantic_map(path, 0.05)
    except ValueError as err:
        msg = str(err)
        assert type(err) is ValueError and msg.startswith(f"{path}: "), msg
        _one_line(msg)
        return
    # loaded: a 2-D integer map of valid ids or a one-hot map with the categories' channels
    if array.ndim == 2:
        assert np.issubdtype(array.dtype, np.integer) and array.dtype != np.bool_
        assert array.min() >= 0 and array.max() < NUM_CATEGORIES
    else:
        assert array.ndim == 3 and array.shape[0] == NUM_CATEGORIES
    h, w = array.shape[-2:]
    assert lay.shape in ((h, w), (h + 2, w + 2)) and lay.free_area_m2 > 0  # a wall border added


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Paths of every value below ``node`` (keys and list indices)."""
    out = []
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in items:
        out.append((*prefix, k))
        if isinstance(v, dict | list):
            out += _paths(v, (*prefix, k))
    return out


JSON = st.recursive(
    st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-(10**30), 10**30),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=8),
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=6,
)
"""Any JSON value (NaN and infinities as Python's json writes them)."""


@FUZZ
@given(data=st.data())
def test_a_mutated_procthor_house_loads_or_names_the_file(data, small_house, tmp_path):
    house = small_house()
    where = data.draw(st.sampled_from(_paths(house)), label="path")
    node = house
    for k in where[:-1]:
        node = node[k]
    if data.draw(st.booleans(), label="drop"):
        del node[where[-1]]
    else:
        node[where[-1]] = data.draw(JSON, label="value")
    path = tmp_path / "mutant.json"
    path.write_text(json.dumps(house))
    try:
        lay = load_procthor_file(path)
    except ValueError as err:
        msg = str(err)
        assert type(err) is ValueError and msg.startswith(f"{path}: "), msg
        _one_line(msg)
        return
    assert lay.free_area_m2 > 0


@FUZZ
@given(data=st.data())
def test_cut_procthor_json_names_the_file(data, small_house, tmp_path):
    text = json.dumps(small_house(), indent=1)
    k = data.draw(st.integers(0, len(text) - 2), label="cut")
    path = tmp_path / "cut.json"
    path.write_text(text[:k])
    with pytest.raises(ValueError) as err:
        load_procthor_file(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: ") and ("invalid JSON" in msg or "expected a house" in msg), msg


ETH_FIELD = st.one_of(
    st.integers(-(10**6), 10**6).map(str),
    st.floats(allow_nan=True, allow_infinity=True, width=64).map(repr),
    st.sampled_from(["nan", "NaN", "inf", "-inf", "1e400", "1_0", "0x1", "", "#", "1,5", "+2"]),
    st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\n\r"), max_size=4),
)


@FUZZ
@given(
    lines=st.lists(st.lists(ETH_FIELD, max_size=6).map("\t".join), max_size=6),
    keep_good=st.booleans(),
)
def test_random_eth_ucy_lines_read_as_finite_rows_or_name_the_file(
    lines, keep_good, eth_text, tmp_path
):
    path = tmp_path / "random.txt"
    path.write_text((eth_text if keep_good else "") + "\n".join(lines), encoding="utf-8")
    try:
        arr = read_annotations(path)
    except ValueError as err:
        msg = str(err)
        assert type(err) is ValueError and msg.startswith(f"{path}: "), msg
        _one_line(msg)
        return
    assert arr.ndim == 2 and arr.shape[1] == 4 and arr.dtype == np.float64
    assert np.isfinite(arr).all() and np.array_equal(arr[:, :2], np.round(arr[:, :2]))


@settings(FUZZ, max_examples=30)
@given(frac=st.floats(0.0, 1.0, exclude_max=True), flip=st.booleans(), data=st.data())
def test_a_cut_or_flipped_checkpoint_is_refused_or_loads(
    frac, flip, data, hero_checkpoint_bytes, tmp_path
):
    """A cut file never loads; a file with one byte changed is refused or loads (a byte of a
    tensor's data changes nothing a reader can check)."""
    raw = bytearray(hero_checkpoint_bytes)
    k = int(frac * len(raw))
    path = tmp_path / "broken.pt"
    if not flip:
        path.write_bytes(bytes(raw[:k]))
        with pytest.raises(FileFormatError, match="not a readable torch file") as err:
            load_checkpoint(path)
        assert str(path) in str(err.value)
        return
    raw[k] ^= data.draw(st.integers(1, 255), label="xor")
    path.write_bytes(bytes(raw))
    try:
        model, env_cfg, _ = load_checkpoint(path)
    except FileFormatError as err:
        assert str(path) in str(err)
        return
    assert sum(p.numel() for p in model.parameters()) > 0 and env_cfg.dt_s > 0
