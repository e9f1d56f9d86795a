"""
The simulator as standalone C
=============================

``symfall codegen MODEL.json -o DIR`` (``symfall.export_c`` in Python) writes the recursion
(newmain) of a fitted model as C with no dependency: the step, the loop, the model's
parameters in ``symfall_model.h``, an example ``main`` and a Makefile.  This example fits the
shipped benchmark, exports it, compiles the example with the system's C compiler and checks
that the compiled program draws the same velocities as ``symfall.simulate`` with the same seed
(one PCG64 stream shared by Python and C).
"""

# %%
# Fit, match and export
# ---------------------
import atexit
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import numpy as np

import symfall

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    model = symfall.fit(symfall.benchmark_path(), replicates=0, chain="none")
    model = symfall.mixture_for_model(model, "uniform")
out = Path(tempfile.mkdtemp(prefix="symfall-c-"))
atexit.register(shutil.rmtree, out, ignore_errors=True)  # the example leaves nothing
files = symfall.export_c(model, out / "model_c")
print("\n".join(sorted(p.name for p in files)))
print((out / "model_c" / "symfall_model.h").read_text()[:900])

# %%
# Compile and run it
# ------------------
# ``make -C model_c && ./model_c/example STEPS SEED`` prints one velocity a line.
cc = shutil.which("cc") or shutil.which("gcc")
subprocess.run(["make", "-s", "-C", str(out / "model_c")], check=True,
               env={"PATH": "/usr/bin:/bin", "CC": cc})
run = subprocess.run([str(out / "model_c" / "example"), "2000", "7"], check=True,
                     capture_output=True, text=True)
c_values = np.array([float(x) for x in run.stdout.split()])
python_values = symfall.simulate(model, 2000, seed=7, backend="python")
print(f"{c_values.size} steps; largest difference from symfall.simulate: "
      f"{np.max(np.abs(c_values - python_values)):.3g} cm/s")

# %%
# The two trajectories
# --------------------
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(9, 3.5))
t = np.arange(c_values.size) * model.data["dt"]
ax.plot(t, c_values, color="#c0392b", lw=0.8, label="compiled C (example 2000 7)")
ax.plot(t, python_values, color="#1f4e79", lw=0.8, ls="--", label="symfall.simulate, seed 7")
ax.set_xlabel("t [s]")
ax.set_ylabel("v [cm/s]")
ax.set_title("The exported simulator against symfall.simulate")
ax.legend(loc="upper right", fontsize=8)
