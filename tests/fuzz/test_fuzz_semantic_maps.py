"""Malformed user ``.npy`` semantic maps (``heronav.layouts.load_semantic_map``): shapes,
dtypes, ids, empty and corrupt files each give a ``ValueError`` naming the file and the
problem."""

import numpy as np
import pytest

from heronav.layouts import FLOOR, NUM_CATEGORIES, WALL, load_semantic_map


def _room(h: int = 8, w: int = 10) -> np.ndarray:
    """An ``h x w`` id map: floor inside a one-cell wall border."""
    a = np.full((h, w), WALL, dtype=np.int64)
    a[1:-1, 1:-1] = FLOOR
    return a


SHAPE = "expected an H x W id map or a C x H x W one-hot map"
IDS = f"category ids must lie in [0, {NUM_CATEGORIES})"
INTEGER = "an H x W map must hold integer category ids"
NO_FLOOR = "the map has no traversable (floor or door) cell"

# (array, words the message must hold after the file name)
ARRAYS = {
    "0d": (np.array(3), [SHAPE, "shape ()"]),
    "1d": (np.zeros(10, np.int64), [SHAPE, "shape (10,)"]),
    "4d": (np.zeros((1, 2, 3, 4), np.int64), [SHAPE, "(1, 2, 3, 4)"]),
    "3d_two_channels": (np.zeros((2, 5, 5)), [f"needs C = {NUM_CATEGORIES} channels", "got 2"]),
    "3d_channels_last": (np.zeros((5, 5, NUM_CATEGORIES), bool), ["got 5"]),
    "float_ids": (_room().astype(np.float64), [INTEGER, "float64"]),
    "float16_ids": (_room().astype(np.float16), [INTEGER, "float16"]),
    "bool_ids": (_room() > 0, [INTEGER, "bool"]),
    "string_ids": (np.full((4, 4), "floor"), [INTEGER, "<U5"]),
    "complex_ids": (_room().astype(np.complex128), [INTEGER, "complex128"]),
    "negative_id": (np.where(_room() == WALL, -1, FLOOR), [IDS, "got [-1, 0]"]),
    "id_too_large": (np.where(_room() == WALL, NUM_CATEGORIES, FLOOR), [IDS, "16]"]),
    "uint64_huge_id": (np.full((4, 4), 2**63, np.uint64), [IDS, str(2**63)]),
    "int8_negative": (np.full((4, 4), -128, np.int8), [IDS, "-128"]),
    "empty_2d": (np.zeros((0, 0), np.int64), [NO_FLOOR]),
    "empty_rows": (np.zeros((0, 7), np.int64), [NO_FLOOR]),
    "empty_3d": (np.zeros((NUM_CATEGORIES, 0, 0), bool), [NO_FLOOR]),
    "all_wall": (np.full((6, 6), WALL, np.int64), [NO_FLOOR]),
    "one_hot_all_zero": (np.zeros((NUM_CATEGORIES, 6, 6), np.uint8), [NO_FLOOR]),
    "one_hot_nan": (np.full((NUM_CATEGORIES, 4, 4), np.nan), [NO_FLOOR]),
}


@pytest.mark.parametrize("case", sorted(ARRAYS))
def test_a_malformed_map_names_file_and_problem(case, tmp_path):
    array, words = ARRAYS[case]
    path = tmp_path / f"{case}.npy"
    np.save(path, array)
    with pytest.raises(ValueError) as err:
        load_semantic_map(path, 0.05)
    msg = str(err.value)
    assert type(err.value) is ValueError and msg.startswith(f"{path}: "), msg
    for w in words:
        assert w in msg, (w, msg)


def _npy_header(shape: tuple[int, ...], dtype: str = "|u1") -> bytes:
    h = f"{{'descr': '{dtype}', 'fortran_order': False, 'shape': {shape}, }}"
    h = h + " " * (117 - len(h)) + "\n"
    return b"\x93NUMPY\x01\x00" + len(h).to_bytes(2, "little") + h.encode()


FILES = {
    "truncated_header": (lambda good: good[:40], "cannot read a numpy .npy array"),
    "truncated_data": (lambda good: good[:-7], "cannot read a numpy .npy array"),
    "huge_declared_shape": (
        lambda good: _npy_header((100_000, 100_000)) + b"\x00" * 64,
        "Expected (100000, 100000) = 10000000000 elements",
    ),
    "negative_declared_shape": (lambda good: _npy_header((-5, 5)), "cannot read a numpy"),
    "object_array": (None, "Object arrays cannot be loaded"),
    "text_file": (lambda good: b"floor floor wall\n", "cannot read a numpy .npy array"),
    "npz_archive": (None, SHAPE),  # np.load gives the archive, not an array
    "missing": (None, "No such file"),
}


@pytest.mark.parametrize("case", sorted(FILES))
def test_a_corrupt_file_names_itself(case, tmp_path):
    make, words = FILES[case]
    good = tmp_path / "good.npy"
    np.save(good, _room())
    path = tmp_path / f"{case}.npy"
    if case == "object_array":
        np.save(path, np.array([None, 1], dtype=object), allow_pickle=True)
    elif case == "npz_archive":
        with path.open("wb") as f:
            np.savez(f, ids=_room())
    elif make is not None:
        path.write_bytes(make(good.read_bytes()))
    with pytest.raises(ValueError) as err:
        load_semantic_map(path, 0.05)
    msg = str(err.value)
    assert msg.startswith(f"{path}: ") and words in msg, msg
    assert isinstance(err.value, ValueError)


def test_the_room_the_cases_spoil_loads():
    from heronav.layouts.semantic_maps import semantic_to_layout

    lay = semantic_to_layout(_room(), 0.05)
    assert lay.shape == (8, 10) and lay.free_area_m2 == pytest.approx(6 * 8 * 0.0025)


@pytest.mark.parametrize("resolution", [0.0, -0.05, None])
def test_a_non_positive_resolution_is_named(resolution, tmp_path):
    path = tmp_path / "room.npy"
    np.save(path, _room())
    with pytest.raises(ValueError, match=r"room\.npy: resolution_m must be positive"):
        load_semantic_map(path, resolution)


def test_an_empty_file_names_itself(tmp_path):
    path = tmp_path / "empty.npy"
    path.write_bytes(b"")
    with pytest.raises(ValueError) as err:
        load_semantic_map(path, 0.05)
    assert str(err.value) == f"{path}: cannot read a numpy .npy array (empty file)"


@pytest.mark.parametrize(
    "array",
    [
        np.full((NUM_CATEGORIES, 3, 3), "x"),
        np.full((NUM_CATEGORIES, 3, 3), b"1"),
        np.ones((NUM_CATEGORIES, 3, 3), np.complex64),
        np.full((NUM_CATEGORIES, 3, 3), np.datetime64("2024-01-01")),
    ],
    ids=["str", "bytes", "complex", "datetime"],
)
def test_a_one_hot_map_of_non_numbers_names_the_dtype(array, tmp_path):
    path = tmp_path / "strings.npy"
    np.save(path, array)
    with pytest.raises(ValueError) as err:
        load_semantic_map(path, 0.05)
    msg = str(err.value)
    assert type(err.value) is ValueError and msg.startswith(f"{path}: "), msg
    assert "C x H x W map must hold real numbers" in msg and str(array.dtype) in msg, msg


@pytest.mark.parametrize("dtype", [np.bool_, np.uint8, np.int32, np.float16, np.float64])
def test_a_one_hot_map_of_any_real_dtype_loads(dtype):
    from heronav.layouts.semantic_maps import semantic_to_layout

    onehot = (_room()[None] == np.arange(NUM_CATEGORIES)[:, None, None]).astype(dtype)
    lay = semantic_to_layout(onehot, 0.05)
    assert lay.free_area_m2 == pytest.approx(6 * 8 * 0.0025)


@pytest.mark.parametrize(
    "resolution",
    [float("nan"), float("inf"), -float("inf"), np.float32("nan"), "0.05", b"0.05", True, [0.05],
     1j],
)  # fmt: skip
def test_a_non_finite_or_non_numeric_resolution_is_named(resolution, tmp_path):
    path = tmp_path / "room.npy"
    np.save(path, _room())
    with pytest.raises(ValueError) as err:
        load_semantic_map(path, resolution)
    msg = str(err.value)
    assert msg.startswith(f"{path}: resolution_m must be positive, got {resolution!r}"), msg
    assert "expected a finite number" in msg and "\n" not in msg, msg


@pytest.mark.parametrize("resolution", [0.05, 0.025, 0.1, np.float32(0.05), 1])
def test_a_real_resolution_of_any_type_loads(resolution, tmp_path):
    path = tmp_path / "room.npy"
    np.save(path, _room())
    lay = load_semantic_map(path, resolution)
    assert lay.free_area_m2 > 0 and lay.metadata["input_resolution_m"] == float(resolution)


@pytest.mark.parametrize(
    ("shape", "resolution"), [((8, 10), 1e6), ((8, 10), 1e300), ((5000, 1), 0.05)]
)
def test_a_map_of_huge_extent_is_refused_naming_the_file(shape, resolution, tmp_path):
    """A map of more than MAX_EXTENT_M a side is refused before any resampling (a resolution
    of 1e6 m would otherwise ask for a grid of terabytes)."""
    from heronav.layouts.semantic_maps import MAX_EXTENT_M

    path = tmp_path / "huge.npy"
    a = np.full(shape, FLOOR, np.int64)
    np.save(path, a)
    with pytest.raises(ValueError) as err:
        load_semantic_map(path, resolution)
    msg = str(err.value)
    assert msg.startswith(f"{path}: the map spans "), msg
    assert f"expected at most {MAX_EXTENT_M} m a side" in msg and "\n" not in msg, msg
