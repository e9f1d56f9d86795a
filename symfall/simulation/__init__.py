"""Stage 6, simulation of the recursion (newmain): the setup from a model
(:mod:`~symfall.simulation.setup`), the random streams (:mod:`~symfall.simulation.streams`), the
three backends (:mod:`~symfall.simulation.backends`; the entry point is :func:`symfall.simulate`),
the generated C kernel (:mod:`~symfall.simulation.kernel`, built and cached by
:mod:`symfall.compiling`), the standalone C export (:mod:`~symfall.simulation.export`),
the paper's baselines (:mod:`~symfall.simulation.baselines`) and the simulator benchmarks
(:mod:`~symfall.simulation.bench`).
"""

from __future__ import annotations

from .setup import SimulationSetup, setup_from_model

__all__ = ["setup_from_model", "SimulationSetup"]
