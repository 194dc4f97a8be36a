"""The merge decision of ``component-av`` in the lane-change case (Example 3.3, Sec. 3.6).

The car starts in the top lane and must merge into the bottom (target) lane. Each discrete step
its planner picks one of the moves of the system's contract in the lane-change game
(:func:`avtest.scenarios.lane_change.lane_change_game`): merge diagonally into the next cell of
the target lane when that cell is free at the next step and the physical gaps to the testers in
front and behind are safe, otherwise drive one cell forward in its lane (in the target lane: only
into a free cell), or stay at the end of the merge zone. Forward and merge mean cruising at the
speed that covers one cell per step; staying means stopping within the cell.

It predicts where the testers will be at the next step from their planned motion (the grounding
hands it their next cells and front-bumper positions: an exact prediction, as the game's system
decides knowing the testers' state it moves against).
"""

from __future__ import annotations

from typing import Any

from avtest.sim.views import MergeView

__all__ = ["plan_merge"]


def plan_merge(view: MergeView, position: float, speed: float, dt: float, min_gap: float) -> dict:
    """The planner's move, target lane and speed; the gap check it made (all for the log)."""
    x, lane = view.cell, view.lane
    ahead_free = view.cell + 1 not in view.testers_next
    # where it would be at the next step cruising (a linear ramp to the cruise speed)
    end = position + (speed + view.cruise) / 2 * dt
    behind = [p for p in view.testers_next_position if p <= end]
    front = [p for p in view.testers_next_position if p > end]
    gap_behind = end - view.length - max(behind) if behind else None
    gap_ahead = min(front) - view.length - end if front else None
    gaps_safe = (gap_behind is None or gap_behind >= min_gap) and (
        gap_ahead is None or gap_ahead >= min_gap
    )
    if lane == 1 and x < view.track and ahead_free and gaps_safe:
        move, target_lane, target = "merge", 2, view.cruise
    elif lane == 1 and x < view.track:
        move, target_lane, target = "forward", 1, view.cruise
    elif lane == 2 and x < view.track + 1 and ahead_free:
        move, target_lane, target = "forward", 2, view.cruise
    else:
        move, target_lane, target = "stay", lane, 0.0
    out: dict[str, Any] = {
        "move": move,
        "lane": target_lane,
        "target_speed": round(target, 4),
        "cell_ahead_free": int(ahead_free),
        "gap_behind": None if gap_behind is None else round(gap_behind, 3),
        "gap_ahead": None if gap_ahead is None else round(gap_ahead, 3),
        "gaps_safe": int(gaps_safe),
    }
    return out
