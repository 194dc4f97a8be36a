"""SUMO through libsumo: the session (:mod:`.session`), what every SUMO grounding shares
(:mod:`.common`) and one grounding module per case (listed in
:data:`avtest.sim.groundings.MODULES`)."""

from avtest.sim.sumo.session import SumoSession, backend_name, sumo_binary

__all__ = ["SumoSession", "backend_name", "sumo_binary"]
