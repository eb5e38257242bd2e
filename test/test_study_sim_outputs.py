"""`study_sim` writes a bag per trial, results.csv, table.md with a frame strip per interface and the
bar chart (short trials)."""

from __future__ import annotations

import csv

import imageio
from ros_graph import next_domain_id

from actionmap_teleop.cli.study_sim import main
from actionmap_teleop.ros.bag import bag_topics, iter_messages


def test_study_sim_writes_bags_table_and_chart(tmp_path, capsys):
    out = tmp_path / "sim"
    rc = main(["--trials", "1", "--interfaces", "mode_switching,scn", "--time-limit", "4", "--out", str(out),
               "--seed", "3", "--domain-id", str(next_domain_id())])
    assert rc == 0, capsys.readouterr().err
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [(r["interface"], r["seed"]) for r in rows] == [("mode_switching", "3"), ("scn", "3")]
    for r in rows:
        assert r["outcome"] in ("full", "partial", "failure"), r  # the task monitor scored it
        assert r["ended_by"] in ("time", "task", "user_done")
        topics = bag_topics(out / r["bag"])
        assert {"/joy", "/joint_states", "/task/events", "/task/outcome"} <= set(topics), topics
        joys = [m.msg for m in iter_messages(out / r["bag"], ["/joy"])]
        assert len(joys) > 50 and all(len(j.axes) == 6 for j in joys)  # ~50 Hz for 4 s
    table = (out / "table.md").read_text()
    assert "mode switching" in table and "SCN" in table and "Wilson" in table
    assert (out / "success_rates.png").stat().st_size > 5000
    for interface in ("mode_switching", "scn"):  # a frame strip per interface, linked from the table
        assert f"![{interface}](strips/{interface}.png)" in table
        strip = imageio.v3.imread(out / "strips" / f"{interface}.png")
        assert strip.shape[0] == 150 and strip.shape[1] >= 6 * 200 and strip.std() > 10  # not blank


def test_study_sim_refuses_unknown_interfaces(capsys):
    try:
        main(["--interfaces", "scn,joystick_of_doom"])
    except SystemExit as err:
        assert err.code == 2
    assert "unknown interface" in capsys.readouterr().err
