"""``heronav bench tables`` killed by SIGKILL (a real subprocess) while it computes: the next call
takes the chunks the killed one finished from the results cache, computes the rest, and writes
the same ``cells.csv`` as an uninterrupted run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest


def _tables(out, cache) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "heronav.cli", "bench", "tables", "--table", "3",
           "--episodes", "8", "--chunk", "1", "--methods", "HERO", "--out", str(out)]  # fmt: skip
    env = {**os.environ, "HERONAV_CACHE": str(cache)}
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


@pytest.mark.slow
def test_a_killed_tables_run_resumes_from_its_finished_chunks(tmp_path):
    ref = _tables(tmp_path / "ref", tmp_path / "cache-ref")
    assert ref.wait(timeout=600) == 0, ref.stderr.read().decode()
    cache = tmp_path / "cache"
    p = _tables(tmp_path / "killed", cache)
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and p.poll() is None:
        done = list((cache / "bench").glob("*.json")) if (cache / "bench").is_dir() else []
        if len(done) >= 3:
            os.kill(p.pid, signal.SIGKILL)
            break
        time.sleep(0.001)
    assert p.wait(timeout=60) == -signal.SIGKILL, "the run ended before it was killed"
    entries = list((cache / "bench").glob("*.json"))
    kept = len(entries)
    assert 3 <= kept < 8
    for e in entries:  # every entry is whole (atomic writes): a kill leaves at most a temp file
        json.loads(e.read_text())
    again = _tables(tmp_path / "again", cache)
    out, err = again.communicate(timeout=600)
    assert again.returncode == 0, err.decode()
    assert f"(the other {kept} from the cache)" in out.decode()
    ref_csv = (tmp_path / "ref" / "cells.csv").read_bytes()
    assert (tmp_path / "again" / "cells.csv").read_bytes() == ref_csv
