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
