"""Quick checks in highway-env (the real one): testers driven by highway-env's dynamics realize
the strategy's cells within their limits, the
built-in policy merges between the testers and waits for each left-turn tester on its own,
verdicts, MCAP logs, the animation, and one-line errors for bad user policies."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from avtest.campaign.runner import run_campaign, run_quick
from avtest.cli import main
from avtest.errors import CampaignError
from avtest.logs.mcap_log import RunLog
from avtest.scenarios import lane_change as lc
from avtest.scenarios import left_turn as lt
from avtest.sim.highway import lane_change as hw_lc
from avtest.sim.highway import left_turn as hw_lt
from avtest.sim.highway.policy import LeftTurnRule
from avtest.synthesis.mcts import MCTSStrategy

from .writers import round_starts

LANE_CHANGE = """
[campaign]
name = "quick_lc"
seeds = [SEEDS]
QUICK
[sut]
kind = "component-av"
faults = ["tracker_overshoot"]

[tests]
merge_front = { case = "lane_change", unit = "merge_front" }
merge_behind = { case = "lane_change", unit = "merge_behind" }

[[run]]
compose = ["merge_front", "merge_behind"]
strategy = "mcts"

[[run]]
compose = ["merge_front", "merge_behind"]
sut = "sumo-default"
"""

LEFT_TURN = """
[campaign]
name = "quick_lt"
seeds = [SEEDS]

[tests]
wait_car = { case = "left_turn", unit = "wait_car" }
wait_ped = { case = "left_turn", unit = "wait_ped" }

[[run]]
compose = ["wait_car", "wait_ped"]
strategy = "rule"
"""


def _campaign(tmp_path: Path, text: str, seeds: str = "1", quick: str = "") -> Path:
    p = tmp_path / "campaign.toml"
    p.write_text(text.replace("SEEDS", seeds).replace("QUICK", quick))
    return p


def _logs(summary: dict) -> list[RunLog]:
    return [RunLog.open(r["log"]) for r in summary["runs"]]


def test_lane_change_testers_follow_the_strategy_and_the_ego_merges_between(tmp_path):
    summary = run_quick(_campaign(tmp_path, LANE_CHANGE, "1, 2"), tmp_path / "out")
    assert [r["verdict"] for r in summary["runs"]] == ["pass", "pass"]
    assert any("[sut] faults, kind ignored" in n for n in summary["notes"])
    assert any("not run again" in n for n in summary["notes"])  # the sumo-default run
    for log, seed in zip(_logs(summary), (1, 2)):
        assert log.meta["simulator"] == "highway-env"
        assert log.meta["strategy"]["name"] == "mcts" and log.meta["strategy"]["seed"] == seed
        # the strategy replayed on the logged system states gives the logged tester cells
        game = lc.lane_change_game(hw_lc.TRACK)
        mcts = MCTSStrategy(game, lc.random_system, lc.merge_cell, seed=seed)
        history = [game.initial]
        decisions = 0
        cell = log.meta["grounding"]["cell"]
        assert cell == pytest.approx(log.meta["scenario"]["cruise"] * hw_lc.ROUND)
        for step in log.steps:
            t = tuple(step["testers"][n]["commanded"] for n in ("t1", "t2"))
            assert step["game"]["unrealized"] == []
            for i, name in enumerate(("t1", "t2")):
                tester = step["testers"][name]
                read_back = math.floor((tester["x"] - hw_lc.X0) / cell)
                assert tester["cell"] == read_back == t[i] == step["labels"][f"x_{name}"]
                assert tester["y"] == pytest.approx(hw_lc.LANE_Y[2], abs=1e-6)
            s = tuple(step["game"]["system"])
            if step["game"]["decision"] == "mcts":
                assert mcts.decide(s, history[-1][1], history) == t
                decisions += 1
            if step["k"] > 0:
                history.append((s, t))
        assert decisions >= 5
        merged = next(s for s in log.steps if s["labels"]["y_sys"] == 2)
        lab = merged["labels"]
        assert lab["x_t1"] + 1 == lab["x_sys"] == lab["x_t2"] - 1  # between the testers
        assert merged["sut"]["y"] > 2.0  # nearer the bottom lane in highway-env itself
        xs = [merged["testers"][n]["x"] for n in ("t1", "t2")]
        assert xs[0] < merged["sut"]["x"] < xs[1]
        assert not any(s["sut"]["crashed"] for s in log.steps)
        assert len(log.components["policy"]) == len(log.steps)  # it acts at every step
        actions = [s["command"]["action"] for s in log.steps]
        assert actions == [c["outputs"]["action"] for c in log.components["policy"]]


def test_lane_change_testers_move_by_dynamics_within_their_limits(tmp_path):
    summary = run_quick(_campaign(tmp_path, LANE_CHANGE, "3, 4"), tmp_path / "out")
    assert [r["verdict"] for r in summary["runs"]] == ["pass", "pass"]
    cruises = set()
    for log in _logs(summary):
        g = log.meta["grounding"]
        lim, dt = g["tester_limits"], log.meta["step_length"]
        cruises.add(g["cruise"])
        assert lim["max_speed"] == g["cruise"] == log.meta["scenario"]["cruise"]
        assert lim["rate"] <= min(lim["accel"], lim["decel"])
        moved = False
        for before, step in zip(log.steps, log.steps[1:]):
            for name in ("t1", "t2"):
                a, b = before["testers"][name], step["testers"][name]
                assert 0.0 <= b["speed"] <= b["max_speed"] <= lim["max_speed"] + 1e-6
                assert -lim["decel"] - 1e-6 <= b["accel_min"] <= b["accel_max"]
                assert b["accel_max"] <= lim["accel"] + 1e-6
                assert -lim["decel"] - 1e-6 <= b["acceleration"] <= lim["accel"] + 1e-6
                dx = math.hypot(b["x"] - a["x"], b["y"] - a["y"])
                assert dx <= lim["max_speed"] * dt + 0.05
                moved = moved or dx > 1.0
        assert moved  # the testers drive, they are not left standing
    assert len(cruises) == 2  # each seed samples its own merge zone


def test_left_turn_waits_for_each_tester_on_its_own(tmp_path):
    summary = run_quick(_campaign(tmp_path, LEFT_TURN), tmp_path / "out")
    assert [r["verdict"] for r in summary["runs"]] == ["pass"]
    assert any("strategy 'rule'" in n for n in summary["notes"])
    (log,) = _logs(summary)
    g = log.meta["grounding"]
    cells = {n: {(c["state"], c["k"]): c for c in g["cells"][n]} for n in ("car", "ped")}
    starts = round_starts(log.steps, g["round_steps"])
    _, mcts = lt.tester_strategy(1)
    history = [(tuple(log.steps[0]["game"]["system"]), tuple(log.steps[0]["game"]["testers"]))]
    car_only, ped_only = [], []
    for step in log.steps:
        t = tuple(step["game"]["testers"])
        commanded = {"car": cells["car"][t[0], t[1]], "ped": cells["ped"][t[2], t[3]]}
        for name in ("car", "ped"):
            tester = step["testers"][name]
            assert tester["commanded"] == commanded[name]
            # the label is the cell the tester's simulated position is in (a range)
            inside = {
                c["state"]
                for c in cells[name].values()
                if (c["lo"] is None or tester["along"] >= c["lo"])
                and (c["hi"] is None or tester["along"] < c["hi"])
            }
            assert inside == {tester["state"]} and step["labels"][name] == tester["state"]
        decision = step["game"]["decision"]
        assert (decision != "held") == (step["k"] in starts), step["k"]
        assert step["game"]["unrealized"] == []  # every move realized by the next round
        s = tuple(step["game"]["system"])
        if decision == "mcts":
            assert mcts.decide(s, history[-1][1], history) == t
        if decision in ("mcts", "off-game"):
            history.append((s, t))
        lab = step["labels"]
        if lab["sys"] == "wait":
            assert step["sut"]["y"] > hw_lt.STOP_Y and step["sut"]["speed"] < hw_lt.STOPPED
            if lab["car"] == "conflict" and lab["ped"] != "crossing":
                car_only.append(step["k"])
            if lab["ped"] == "crossing" and lab["car"] != "conflict":
                ped_only.append(step["k"])
        if lab["sys"] in ("turn", "done"):
            assert lab["car"] == lab["ped"] == "gone"
    assert car_only and ped_only and not set(car_only) & set(ped_only)
    assert len(history) >= 8  # the strategy answered at many rounds
    assert log.steps[-1]["labels"]["sys"] == "done"


def test_left_turn_testers_move_by_dynamics_within_their_limits(tmp_path):
    summary = run_quick(_campaign(tmp_path, LEFT_TURN, "2, 3"), tmp_path / "out")
    assert [r["verdict"] for r in summary["runs"]] == ["pass", "pass"]
    for log in _logs(summary):
        g, dt = log.meta["grounding"], log.meta["step_length"]
        limits = g["tester_limits"]
        assert limits["car"] == {"max_speed": 10.0, "max_accel": 3.0, "max_decel": 4.5}
        assert limits["ped"]["max_speed"] == 1.5
        # every move fits in a round with the declared limits
        assert max(g["move_seconds"].values()) < g["round_steps"] * dt
        first = log.steps[0]["testers"]
        # the car stands at its own stop line (its front 0.3 m before the junction)
        assert first["car"]["along"] == pytest.approx(-g["junction"] - 0.3, abs=1e-6)
        assert first["car"]["speed"] == first["ped"]["speed"] == 0.0
        travelled = {"car": 0.0, "ped": 0.0}
        for before, step in zip(log.steps, log.steps[1:]):
            for name, x in (("car", g["car_x"]), ("ped", g["cross_x"])):
                lim, a, b = limits[name], before["testers"][name], step["testers"][name]
                assert 0.0 <= b["speed"] <= b["max_speed"] <= lim["max_speed"] + 1e-6
                assert -lim["max_decel"] - 1e-6 <= b["accel_min"] <= b["accel_max"]
                assert b["accel_max"] <= lim["max_accel"] + 1e-6
                assert -lim["max_decel"] - 1e-6 <= b["acceleration"] <= lim["max_accel"] + 1e-6
                d = math.hypot(b["x"] - a["x"], b["y"] - a["y"])
                assert d <= lim["max_speed"] * dt + 0.05, (name, step["k"])
                assert b["x"] == pytest.approx(x, abs=1e-6) and b["y"] >= a["y"] - 1e-6
                travelled[name] += d
        # the testers really drive: the car through the junction, the pedestrian over the lane
        assert travelled["car"] > 30.0 and travelled["ped"] > 5.0, travelled
        last = log.steps[-1]["testers"]
        assert last["car"]["state"] == last["ped"]["state"] == "gone"


#: a left-turn system that waits for the oncoming car only (its pedestrian check never fires)
ignores_pedestrians = LeftTurnRule(hw_lt.STOP_Y, hw_lt.CAR_X, math.inf, 2 * hw_lt.SPEEDS[1])


@pytest.mark.parametrize("seed", [1, 2])
def test_left_turn_policy_that_ignores_the_pedestrian_fails(tmp_path, seed):
    # seeds where the strategy sends the car first and then the pedestrian
    summary = run_quick(
        _campaign(tmp_path, LEFT_TURN, str(seed)),
        tmp_path / "o",
        policy="tests.sim.test_highway:ignores_pedestrians",
    )
    (run,) = summary["runs"]
    assert run["verdict"] == "fail" and "G yield" in run["reason"], run["reason"]
    step = next(m["step"] for m in run["monitors"] if m["formula"] == "G yield")
    s = RunLog.open(run["log"]).steps[step]
    assert s["labels"]["sys"] == "turn" and s["labels"]["ped"] == "crossing"
    # the pedestrian is on the exit lane where highway-env moved it, not placed there
    lo, hi = RunLog.open(run["log"]).meta["grounding"]["exit_lane"]
    assert lo <= s["testers"]["ped"]["y"] < hi and s["game"]["unrealized"] == []


def test_quick_true_makes_avtest_run_use_highway_env(tmp_path):
    path = _campaign(tmp_path, LANE_CHANGE, quick="quick = true")
    summary = run_campaign(path, tmp_path / "out")
    assert summary["simulator"] == "highway-env"
    assert [r["verdict"] for r in summary["runs"]] == ["pass"]
    assert (tmp_path / "out" / "report.html").read_text().count("highway-env") >= 1


@pytest.mark.parametrize("text", [LANE_CHANGE, LEFT_TURN], ids=["lane_change", "left_turn"])
def test_same_seed_same_log_bytes(tmp_path, text):
    path = _campaign(tmp_path, text)
    a = run_quick(path, tmp_path / "a")["runs"][0]["log"]
    b = run_quick(path, tmp_path / "b")["runs"][0]["log"]
    assert Path(a).read_bytes() == Path(b).read_bytes()


def _stable(summary_json: Path) -> dict:
    """summary.json without what depends on where and how long it ran."""
    summary = json.loads(summary_json.read_text())
    summary.pop("out", None)
    for r in summary["runs"]:
        r.pop("log", None)
        r.pop("times", None)
    return summary


def test_workers_give_the_same_summary(tmp_path):
    path = _campaign(tmp_path, LANE_CHANGE, "1, 2")
    assert main(["quick", str(path), "--out", str(tmp_path / "one")]) == 0
    assert main(["quick", str(path), "--out", str(tmp_path / "two"), "--workers", "2"]) == 0
    assert main(["quick", str(path), "--out", str(tmp_path / "dask"), "--dask-local", "2"]) == 0
    one = _stable(tmp_path / "one" / "summary.json")
    two = _stable(tmp_path / "two" / "summary.json")
    assert _stable(tmp_path / "dask" / "summary.json") == one
    assert len(one["runs"]) == 2 and one == two


def test_render_writes_an_animation(tmp_path, capsys):
    from PIL import Image

    gif = tmp_path / "out.gif"
    rc = main(["quick", str(_campaign(tmp_path, LEFT_TURN)), "--out", str(tmp_path / "o"),
               "--render", str(gif)])  # fmt: skip
    assert rc == 0
    assert f"animation: {gif}" in capsys.readouterr().out
    with Image.open(gif) as im:
        assert im.n_frames >= 10 and im.size == (600, 600)


@pytest.mark.parametrize(
    "policy",
    [
        "nosuchmodule_xyz:policy",
        "tests.sim.highway_policies:nope",
        "tests.sim.highway_policies",
        "tests.sim.highway_policies:out_of_space",
        "tests.sim.highway_policies:not_an_int",
    ],
)
def test_bad_user_policy_is_one_line_exit_2(tmp_path, capsys, policy):
    out = tmp_path / "o"
    rc = main(
        ["quick", str(_campaign(tmp_path, LANE_CHANGE)), "--out", str(out), "--policy", policy]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert err[-1].startswith("error: policy ") and policy in err[-1]
    assert not [line for line in err if line.startswith("error")][1:]
    assert not out.exists() and not out.with_name("o.partial").exists()


@pytest.mark.parametrize(
    "text, policy, verdict, reason",
    [
        (LANE_CHANGE, "keep_lane", "fail", "F merged"),
        (LANE_CHANGE, "merge_now", "fail", "collided with t1"),
        (LEFT_TURN, "go", "fail", "dyn_sys"),
    ],
)
def test_faulty_user_policies_fail(tmp_path, text, policy, verdict, reason):
    summary = run_quick(
        _campaign(tmp_path, text), tmp_path / "o", policy=f"tests.sim.highway_policies:{policy}"
    )
    (run,) = summary["runs"]
    assert run["verdict"] == verdict and reason in run["reason"]
    assert run["sut"] == f"tests.sim.highway_policies:{policy}"


def test_a_case_without_highway_grounding_is_an_error(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('[tests]\nt2 = { case = "pedestrian", unit = "t2" }\n[[run]]\ntest = "t2"\n')
    with pytest.raises(CampaignError, match="cannot run in highway-env"):
        run_quick(p, tmp_path / "o")


def test_quick_must_be_a_boolean(tmp_path):
    path = _campaign(tmp_path, LANE_CHANGE, quick='quick = "yes"')
    with pytest.raises(CampaignError, match="quick must be true or false"):
        run_campaign(path, tmp_path / "o")


def test_the_scene_has_highway_envs_road_and_every_actor_is_on_it(tmp_path):
    """The log's scene draws highway-env's lanes (its road network, as the actors' x/y use
    it), and the system's car is on one of them at every step."""
    from avtest.campaign.animation import scene_frames
    from avtest.campaign.figures import track_map_svg

    summary = run_quick(_campaign(tmp_path, LANE_CHANGE, "1"), tmp_path / "out")
    log = _logs(summary)[0]
    road, frames, _, _ = scene_frames(log)
    lanes = [shape for shape in road if "thickness" in shape]
    assert len(lanes) >= 2 and len(frames) == len(log.steps)

    def on_a_lane(x: float, y: float) -> bool:
        for lane in lanes:
            (a, b) = lane["points"][0], lane["points"][-1]
            lo, hi = sorted((a["x"], b["x"]))
            straight = abs(a["y"] - b["y"]) < 1e-9
            if straight and lo <= x <= hi and abs(y - a["y"]) <= lane["thickness"] / 2 + 1e-6:
                return True
        return False

    assert all(on_a_lane(s["sut"]["x"], s["sut"]["y"]) for s in log.steps)
    assert track_map_svg(log) is not None  # the report's map now has a road to draw on
