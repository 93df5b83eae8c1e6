import pathlib

import pytest

ray = pytest.importorskip("ray")

from weave import _core  # noqa: E402
from weave.sweep import run_keys, sweep  # noqa: E402

EXPERIMENT = """
name = "tiny-sweep"
title = "Two runs for the Ray sweep test"
kind = "benchmark-table"

[grid]
scenario = "basel-peak"
baseline = "hdm"
benchmarks = ["hlc-l"]
penetrations = [0.4]
seeds = [7]
duration_s = 60.0
"""


def test_a_two_task_ray_sweep_writes_the_serial_summary(tmp_path):
    exp = tmp_path / "exp"
    exp.mkdir()
    f = exp / "tiny.toml"
    f.write_text(EXPERIMENT)
    assert len(run_keys(str(f), False)) == 2
    serial = pathlib.Path(_core.summarise(str(f), str(tmp_path / "serial"), False, "cv"))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        swept = pathlib.Path(sweep(str(f), str(tmp_path / "ray"), predictor="cv"))
    finally:
        ray.shutdown()
    assert swept.read_text() == serial.read_text()
    assert len(swept.read_text().strip().splitlines()) == 3
