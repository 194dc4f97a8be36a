"""avtest: scenario testing for autonomous driving built on formal methods.

Layers (each imports only from those below it): cli, bench, campaign, sim, diagnostics,
scenarios, synthesis, contracts, logs, logic, errors. See DESIGN.md.
"""

__version__ = "0.1.0"
