"""Term provenance, the diagnostics graph and map, TRACE/DIAGNOSE and reports (Chapter 5).

Modules: ``terms`` (linear inequalities, exact), ``system_file`` (components as IO contracts in
a composition order, Defs. 5.1 and 5.4), ``provenance`` (minimal Farkas certificates),
``graph`` (Pacti composition, Defs. 5.3 and 5.5, Eq. 5.2, FINDCAUSEFORASSUMPTION),
``diagnose`` (Algorithms 5.1 and 5.2, ``avtest diagnose``), ``report`` (HTML and drawing).
"""
