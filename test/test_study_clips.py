"""`study --clips`: a clip per data-driven map of the participant's schedule, of what the stick does,
run through the real graph and rendered with the blind label only; the session then names it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from ros_graph import next_domain_id

from actionmap_teleop.cli.study import CLIP_DIRECTIONS, CLIP_PUSH_S, CLIP_REST_S, main


def test_clips_show_each_map_under_its_blind_label(tmp_path: Path, capfd) -> None:
    import imageio.v3 as iio

    study = tmp_path / "study"
    argv = ["--participant", "2", "--study-dir", str(study), "--maps", "scn", "--no-baseline",
            "--domain-id", str(next_domain_id())]
    assert main([*argv, "--clips", "--clip-size", "96x72", "--clip-fps", "4"]) == 0
    out, err = capfd.readouterr()
    clip = study / "participant_02" / "clips" / "A.mp4"
    assert f"study: clip for interface A: {clip}" in out
    frames = iio.imread(clip)
    seconds = len(CLIP_DIRECTIONS) * (CLIP_PUSH_S + CLIP_REST_S)
    # On the sim's clock (a lockstep run), not at the speed this machine computed it.
    assert abs(len(frames) - seconds * 4) <= 2, len(frames)
    assert frames.shape[1:] == (72, 96, 3)
    moved = np.abs(frames[0].astype(int) - frames[len(frames) // 8].astype(int)).mean()
    assert moved > 1.0, "the arm did not move in the clip"
    assert "scn" not in (out + err).replace(str(tmp_path), "").lower(), out + err  # blind on screen
    assert "loaded SCN map" in (clip.parent / "clips.log").read_text()  # the nodes' logs went there

    # The session names the clip before the interface's first trial.
    answers = tmp_path / "answers.yaml"
    answers.write_text(
        "questionnaires:\n  A:\n"
        "    tlx: {mental: 50, physical: 50, temporal: 50, performance: 50, effort: 50, frustration: 50}\n"
        "    likert: {intuitive: 4, precise: 4, smooth: 4, undo: 4, control: 4}\n")
    assert main([*argv, "--training-trials", "1", "--testing-trials", "1", "--trial-seconds", "1",
                 "--joy", "script", "--participant-input", str(answers)]) == 0
    out = capfd.readouterr().out
    shown = out.index(f"show the clip of what the stick does with interface A: {clip}")
    assert out.index("=== interface A") < shown < out.index("interface A, trial 1/2")
