import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def tiny_peak(tmp_path):
    """The peak scenario with a 4-s warm-up and 3 s measured: cheap resets."""
    import weave

    text = (ROOT / "scenarios" / "basel_peak.toml").read_text()
    s = weave.Scenario.from_toml(text)
    toml = s.to_toml().replace(f"warmup_s = {s.warmup_s}", "warmup_s = 4.0").replace(
        f"duration_s = {s.duration_s}", "duration_s = 3.0"
    )
    path = tmp_path / "tiny.toml"
    path.write_text(toml)
    return weave.Scenario.load(str(path))


def weave_binary():
    """The `weave` CLI: $WEAVE_BIN, else the release or the debug build (`cargo test --workspace`
    builds target/debug/weave; the metrics do not depend on the optimisation level)."""
    if os.environ.get("WEAVE_BIN"):
        return os.environ["WEAVE_BIN"]
    for profile in ["release", "debug"]:
        p = ROOT / "target" / profile / "weave"
        if p.exists():
            return str(p)
    return None
