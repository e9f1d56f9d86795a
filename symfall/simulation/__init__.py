"""Stage 6, simulation of the recursion (newmain): the setup from a model
(:mod:`~symfall.simulation.setup`), the random streams (:mod:`~symfall.simulation.streams`), the
three backends and :func:`simulate` (:mod:`~symfall.simulation.backends`), the generated C kernel
(:mod:`~symfall.simulation.kernel`, built and cached by :mod:`~symfall.simulation.build`), the
standalone C export (:mod:`~symfall.simulation.export`), the paper's baselines and the simulator
benchmarks.
"""

from __future__ import annotations

from .setup import SimulationSetup, setup_from_model, simulate

__all__ = ["simulate", "setup_from_model", "SimulationSetup"]
