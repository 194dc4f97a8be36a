"""User policies for the highway-env quick-check tests (``package.module:callable``)."""

from __future__ import annotations


def keep_lane(obs):
    """Never changes lane (IDLE): a lane-change system that never merges."""
    return 1


def merge_now(obs):
    """Merges at once (LANE_RIGHT), whatever is in the bottom lane."""
    return 2


def go(obs):
    """The left turn without waiting (FASTER)."""
    return 2


def out_of_space(obs):
    """An action no DiscreteMetaAction space has."""
    return 7


def not_an_int(obs):
    return "left"


class Agent:
    """A stable-baselines3-like model: ``Agent.predict`` is not what quick mode calls."""

    def predict(self, obs):
        return 1, None


model = Agent()
