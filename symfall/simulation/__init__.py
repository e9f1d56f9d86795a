"""Stage 5, simulation of the recursion (newmain): the setup from a model and the three
backends (:mod:`~symfall.simulation.setup`), the generated C kernel
(:mod:`~symfall.simulation.kernel`), the standalone C export (:mod:`~symfall.simulation.export`),
the paper's baselines and the simulator benchmarks.
"""

from __future__ import annotations
