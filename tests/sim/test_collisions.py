"""SUMO's collision detection feeds the ``collision`` label and the guarantee G !collision that
every system has (issue #16): a car that runs over the pedestrian fails it at the step SUMO
reported the collision; a correct car keeps it; every SUMO step in between is checked."""

from __future__ import annotations

from avtest.campaign.runner import run_campaign
from avtest.campaign.verdict import NO_COLLISION
from avtest.logs.mcap_log import RunLog

CAMPAIGN = """
[campaign]
name = "collisions"
seeds = [1]

[sut]
kind = "{sut}"
params = {params}

[tests]
t2 = {{ case = "pedestrian", unit = "t2" }}
t3 = {{ case = "pedestrian", unit = "t3" }}

[[run]]
compose = ["t2", "t3"]
"""


def _run(tmp_path, sut: str, params: str = "{}") -> tuple[dict, RunLog]:
    path = tmp_path / f"{sut.split(':')[-1]}.toml"
    path.write_text(CAMPAIGN.format(sut=sut, params=params))
    summary = run_campaign(path, tmp_path / path.stem)
    (run,) = summary["runs"]
    return run, RunLog.open(run["log"])


def test_running_over_the_pedestrian_fails_no_collision_at_sumos_step(tmp_path):
    run, log = _run(tmp_path, "tests.sim.reckless_sut:Reckless")
    assert run["verdict"] == "fail"
    (monitor,) = [m for m in run["monitors"] if m["formula"] == NO_COLLISION]
    reported = [s["k"] for s in log.steps if ["ego", "ped"] in s["sumo_collisions"]]
    assert reported, "SUMO reported no collision of the car with the pedestrian"
    assert not monitor["holds"] and monitor["step"] == reported[0]
    assert [s["k"] for s in log.steps if s["labels"]["collision"]] == reported
    assert f"{NO_COLLISION} at step {reported[0]}" in run["reason"]


def test_a_correct_car_keeps_no_collision(tmp_path):
    run, log = _run(tmp_path, "component-av", '{ visibility = "high" }')
    assert run["verdict"] == "pass"
    (monitor,) = [m for m in run["monitors"] if m["formula"] == NO_COLLISION]
    assert monitor["holds"]
    assert all(s["sumo_collisions"] == [] and s["labels"]["collision"] is False for s in log.steps)


def test_collisions_of_every_sumo_step_are_collected():
    """A collision SUMO reports at an intermediate SUMO step of a discrete step is kept."""
    from avtest.sim.sumo.session import SumoSession

    class Reported:
        def __init__(self, collider, victim):
            self.collider, self.victim = collider, victim

    class FakeSimulation:  # only the collision reports are replaced: SUMO itself is not run
        def __init__(self):
            self.n = 0

        def getCollisions(self):
            self.n += 1
            return [Reported("ego", "ped")] if self.n == 2 else []

    class FakeTraci:
        simulation = FakeSimulation()

        def simulationStep(self):
            pass

    session = SumoSession.__new__(SumoSession)
    session.ts, session._collisions = FakeTraci(), []
    session.step(5)
    assert session.collisions() == [("ego", "ped")]
    session.clear_collisions()
    assert session.collisions() == []
