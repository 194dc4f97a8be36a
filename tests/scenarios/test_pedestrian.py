def test_gr1_tester_agrees_with_the_rule_on_nominal_approaches():
    """The GR(1) pedestrian tester steps on where the rule does, whenever the car reaches full
    speed before the rule's trigger cell and then drives one cell per step (the grounding's full
    speed); random accelerations (one level at most per step) and advances, seeded."""
    import random

    from avtest.scenarios.pedestrian import (
        BRAKING,
        CHAPTER_3,
        V_MAX,
        Geometry,
        GR1StepOnStrategy,
        StepOnStrategy,
    )

    checked = 0
    for g in (CHAPTER_3, Geometry(road_end=40, crosswalk=32)):
        last = g.crosswalk - 2 - BRAKING
        for seed in range(60):
            rng = random.Random(seed)
            rule, agent = StepOnStrategy(g), GR1StepOnStrategy(g)
            x, v, decisions, full_before = 0, 0, [], False
            while x <= g.road_end and len(decisions) < 200:
                state = {"x_car": x, "v": v, "ped": "off", "vis": "high"}
                decisions.append((rule.decide(state)["ped"], agent.decide(state)["ped"]))
                if decisions[-1][0] == "cw":
                    break
                moves = v == V_MAX or (v > 0 and rng.random() < 0.6)
                v = min(v + (rng.random() < 0.5), V_MAX)
                x += 1 if moves else 0
                full_before |= v == V_MAX and x < last
            if not full_before:
                continue
            checked += 1
            assert [r for r, _ in decisions] == [a for _, a in decisions], (g, seed)
            assert agent.trigger == {"x_car": last, "v": V_MAX}
    assert checked >= 40


def test_the_tester_is_synthesized_from_the_runs_own_objective():
    """Sec. 3.6 on Example 3.1: the goal states follow from the objective (judged by the
    monitors on a correct car's execution), so a different objective gives a different tester."""
    import pytest

    from avtest.errors import Infeasible
    from avtest.scenarios.pedestrian import (
        V_LOW,
        V_MAX,
        Geometry,
        GR1StepOnStrategy,
        nominal_execution,
        unit_tests,
    )

    g = Geometry(road_end=40, crosswalk=28)
    units = unit_tests()
    t23 = GR1StepOnStrategy(g, str(units["t2"].compose(units["t3"]).objective.guarantee))
    assert t23.visibility == "high" and not t23.never
    # t3: the car at full speed, the braking distance before the crossing (BRAKING = 4)
    assert t23.goals == {(x, V_MAX) for x in range(V_MAX - 1, g.crosswalk - 4)}
    t1 = GR1StepOnStrategy(g, str(units["t1"].objective.guarantee))  # G vis = low
    assert t1.visibility == "low" and all(v <= V_LOW for _, v in t1.goals)
    assert max(x for x, _ in t1.goals) == g.crosswalk - 2  # seen within 2 cells, stops in 1
    never = GR1StepOnStrategy(g, "init_car & G vis = high & G !ped_cw")
    assert never.never and never.goals == frozenset()
    with pytest.raises(Infeasible, match="cannot force"):
        GR1StepOnStrategy(g, "F(ped_cw & x_car = 39)")  # the car could not stop: never safe
    # on the same approach the three testers decide differently
    decisions = {}
    for name, s in (("t23", t23), ("t1", t1), ("never", never)):
        run = nominal_execution(g, s.visibility, None)
        decisions[name] = next((k for k, st in enumerate(run) if s.decide(st)["ped"] == "cw"), None)
    assert decisions["never"] is None and decisions["t1"] != decisions["t23"]


def test_testers_of_one_geometry_share_one_solved_game_but_not_their_decisions():
    """The tester's game is solved once per geometry and process (every system under test of a
    seed plays the same one); each tester keeps its own decisions, and a game built afresh has
    the same winning region."""
    import numpy as np

    from avtest.scenarios import pedestrian
    from avtest.scenarios.pedestrian import Geometry, GR1StepOnStrategy, nominal_execution

    g = Geometry(road_end=40, crosswalk=30)
    a, b = GR1StepOnStrategy(g), GR1StepOnStrategy(g)
    assert a.game is b.game
    game, win = a.game, a.win
    for state in nominal_execution(g, "high", None):  # a steps on during a nominal approach
        if a.decide(state)["ped"] == "cw":
            break
    assert a.stepped and not b.stepped
    assert b.decide({"x_car": 0, "v": 0, "ped": "off", "vis": "high"}) == {"ped": "off"}
    pedestrian._tester_game.cache_clear()
    fresh = GR1StepOnStrategy(g)
    assert fresh.game is not game and np.array_equal(fresh.win, win)
    assert int(win.sum()) == fresh.summary()["winning_states"]


def test_a_process_keeps_its_plans_per_cache_folder_and_none_with_the_cache_off(
    tmp_path, monkeypatch
):
    from avtest.scenarios import pedestrian
    from avtest.scenarios.pedestrian import Geometry

    g, objective = Geometry(road_end=30, crosswalk=22), pedestrian._T2_T3_OBJECTIVE
    monkeypatch.setenv("AVTEST_CACHE_DIR", str(tmp_path / "a"))
    first = pedestrian.tester_plan(g, objective, "high")
    for stored in (tmp_path / "a").rglob("*.json"):
        stored.unlink()  # the process's plan, not the file, answers again
    assert pedestrian.tester_plan(g, objective, "high") is first
    assert not list((tmp_path / "a").rglob("*.json"))
    monkeypatch.setenv("AVTEST_CACHE_DIR", str(tmp_path / "b"))  # another folder: its own
    other = pedestrian.tester_plan(g, objective, "high")
    assert other == first and other is not first
    assert len(list((tmp_path / "b").rglob("*.json"))) == 1
    monkeypatch.setenv("AVTEST_CACHE_DIR", "off")  # off: synthesized each time
    assert pedestrian.tester_plan(g, objective, "high") is not pedestrian.tester_plan(
        g, objective, "high"
    )
    assert pedestrian.tester_plan(g, objective, "low") == pedestrian._stored_plan(
        g, objective, "low"
    )


def test_the_testers_plan_from_disk_is_the_plan_synthesized(tmp_path, monkeypatch):
    """A tester's plan kept on disk is exactly the one synthesized afresh (goals, step-on
    states, game size), and a tester playing it decides as one that synthesized it."""
    from avtest.scenarios import pedestrian
    from avtest.scenarios.pedestrian import Geometry, GR1StepOnStrategy, nominal_execution

    monkeypatch.setenv("AVTEST_CACHE_DIR", str(tmp_path))
    g = Geometry(road_end=36, crosswalk=27)
    computed = pedestrian.tester_plan(g, pedestrian._T2_T3_OBJECTIVE, "high")
    assert len(list(tmp_path.rglob("*.json"))) == 1
    pedestrian._weather.cache_clear()
    pedestrian._tester_game.cache_clear()
    pedestrian._PLANS.clear()  # this process's plans: the next one is read from disk
    assert pedestrian.tester_plan(g, pedestrian._T2_T3_OBJECTIVE, "high") == computed
    assert computed["step_on"] and computed["realizable"]
    from_disk = GR1StepOnStrategy(g)
    monkeypatch.setenv("AVTEST_CACHE_DIR", "off")
    synthesized = GR1StepOnStrategy(g)
    assert from_disk.summary() == synthesized.summary()
    run = nominal_execution(g, "high", None)
    assert [from_disk.decide(st) for st in run] == [synthesized.decide(st) for st in run]
    # the step-on states are the game's: where only stepping on stays in W
    assert from_disk.step_on == synthesized._solved()[2]
