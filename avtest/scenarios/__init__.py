"""The case library: test structures with the arenas that give them meaning.

Each case module (``pedestrian``: Example 3.1, ``aircraft``: Example 3.2, ``lane_change``:
Example 3.3, ``left_turn``: Example 3.4, ``alice``: Section 5.4, ``route``: Chapter 4 on roads,
and the rest listed in :data:`avtest.scenarios.case.LIBRARY`) registers its
:class:`~avtest.scenarios.case.Case`; :func:`case` finds one by name, :func:`case_names` lists
them.
"""

from avtest.scenarios.case import Case, GameSearch, Parameter, case, case_names, register

__all__ = ["Case", "GameSearch", "Parameter", "case", "case_names", "register"]
