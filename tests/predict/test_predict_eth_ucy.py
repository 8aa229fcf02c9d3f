import gzip

import numpy as np
import pytest

from heronav.predict import eth_ucy
from heronav.predict.eth_ucy import load_split, read_annotations, windows_from_annotations

# the data README's table: (windows, pedestrian-windows) for train / val / test
README_COUNTS = {
    "eth": [(2785, 29809), (660, 5349), (70, 181)],
    "hotel": [(2594, 29152), (621, 5136), (301, 1053)],
    "univ": [(2076, 9231), (530, 2708), (947, 24334)],
    "zara1": [(2322, 28010), (605, 5118), (602, 2253)],
    "zara2": [(2112, 25507), (501, 4173), (921, 5833)],
}


@pytest.mark.parametrize("scene", eth_ucy.SCENES)
def test_window_counts_equal_readme(scene):
    for split, expected in zip(eth_ucy.SPLITS, README_COUNTS[scene], strict=True):
        d = load_split(scene, split)
        assert (len(d), d.num_pedestrians) == expected, (scene, split)
        assert d.obs.shape[1:] == (8, 2) and d.future.shape[1:] == (12, 2)
        assert d.sizes.min() >= 2


def test_vendored_files_match_sha256sums():
    import hashlib

    folder = eth_ucy.data_dir()
    lines = (folder / "SHA256SUMS").read_text().split("\n")
    sums = dict(reversed(line.split()) for line in lines if line)
    assert len(sums) == 24
    for name, digest in sums.items():
        raw = gzip.decompress((folder / (name + ".gz")).read_bytes())
        assert hashlib.sha256(raw).hexdigest() == digest, name


def test_windows_need_full_presence_and_two_pedestrians():
    rows = []
    for f in range(22):  # ped 1 present at frames 0..21, ped 2 at 0..19, ped 3 at 1..21
        rows.append([f * 10, 1, f, 0.0])
        if f < 20:
            rows.append([f * 10, 2, f, 1.0])
        if f >= 1:
            rows.append([f * 10, 3, f, 2.0])
    w = windows_from_annotations(np.array(rows, dtype=float))
    # starts 0 (peds 1, 2), 1 (peds 1, 3), 2 (peds 1, 3)
    assert [len(o) for o, _ in w] == [2, 2, 2]
    obs, fut = w[0]
    assert obs[0, :, 0].tolist() == list(range(8)) and fut[1, -1].tolist() == [19.0, 1.0]


def test_malformed_file_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("10\t1\t0.5\t0.5\n20\t1\tabc\t0.5\n")
    with pytest.raises(ValueError, match=r"bad.txt: line 2: 'abc' is not a number"):
        read_annotations(bad)
    short = tmp_path / "short.txt.gz"
    short.write_bytes(gzip.compress(b"10\t1\t0.5\t0.5\n20\t1\t0.5\n"))
    with pytest.raises(ValueError, match=r"short.txt.gz: line 2: .* 3 fields, expected 4"):
        read_annotations(short)
    frac = tmp_path / "frac.txt"
    frac.write_text("10\t1\t0.5\t0.5\n20.5\t1\t0.5\t0.5\n")
    with pytest.raises(ValueError, match="line 2: frame and pedestrian ids must be integers"):
        read_annotations(frac)


def test_unknown_scene_and_split():
    with pytest.raises(ValueError, match="unknown ETH/UCY scene 'zara3'"):
        load_split("zara3", "test")
    with pytest.raises(ValueError, match="unknown split 'dev'"):
        load_split("eth", "dev")


def test_leave_one_out_never_trains_on_the_test_recording():
    for scene, held in eth_ucy.TEST_RECORDINGS.items():
        files = eth_ucy.split_files(scene, "train") + eth_ucy.split_files(scene, "val")
        assert not any(f.startswith(r + "_") for f in files for r in held)
        assert len(files) == 2 * (8 - len(held))
