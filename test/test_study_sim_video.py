"""`study_sim --video`: every trial's bag is rendered to an MP4 beside it, showing the interface."""

from __future__ import annotations

from pathlib import Path

from actionmap_teleop.cli.study_sim import parse_args, run


def test_each_trial_gets_its_video(tmp_path: Path) -> None:
    import imageio.v3 as iio

    from actionmap_teleop.sim.run_log import CUP_STATE, load_run

    out = tmp_path / "sim"
    rows = run(parse_args(["--trials", "1", "--interfaces", "scn", "--time-limit", "2", "--out", str(out),
                           "--video", "--video-fps", "2", "--video-size", "160x120"]), say=lambda *_: None)
    assert len(rows) == 1
    bag = out / "bags" / "scn_0"
    recorded = load_run(bag)
    assert recorded.info["interface"] == "scn" and len(recorded.stream(CUP_STATE)) > 10
    frames = iio.imread(out / "bags" / "scn_0.mp4")
    assert frames.shape[1:] == (120, 160, 3) and abs(len(frames) - (int(recorded.duration * 2) + 1)) <= 1
    assert frames[-1].mean() > 40 and frames[-1].std() > 20
