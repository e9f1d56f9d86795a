"""
A campaign: how the model changes with the fluid
================================================

A group drops balls into fluids of several concentrations and asks how v̄, ε, ω² and the bursts
change with them.  ``symfall.Campaign`` takes a table of data files and their conditions (or a
TOML spec, ``symfall campaign SPEC.toml -o DIR``), fits each file with the default method,
matches and simulates it, and returns one row a run.  Here: four synthetic series (the
benchmark's generator at two ball diameters and two concentrations, 8 000 samples each) on one
local Dask worker.
"""

# %%
# The data files and their conditions
# -----------------------------------
import atexit
import shutil
import tempfile
from pathlib import Path

import pandas as pd

from symfall.series.campaign_data import condition_parameters
from symfall.series.synthetic import benchmark_csv_text, generate_benchmark

work = Path(tempfile.mkdtemp(prefix="symfall-campaign-"))
atexit.register(shutil.rmtree, work, ignore_errors=True)  # the example leaves nothing
rows = []
for i, (ball_mm, conc) in enumerate([(2.5, 40), (2.5, 80), (3.5, 40), (3.5, 80)]):
    series = generate_benchmark(8000, seed=100 + i, params=condition_parameters(ball_mm, conc))
    name = f"ball{ball_mm}mm-{conc}mM.csv"
    (work / name).write_text(benchmark_csv_text(series))
    rows.append({"data": name, "ball_mm": ball_mm, "concentration_mM": conc})
table = pd.DataFrame(rows)
print(table)

# %%
# Run it
# ------
# One row a run, written as each run finishes (a rerun does only what is missing).
import symfall

camp = symfall.Campaign(table, base=work, title="two balls, two concentrations")
result = camp.run(work / "results", workers=1, progress=False)
print(result[["data", "ball_mm", "concentration_mM", "vbar", "epsilon", "omega2",
              "admissible"]].to_string(index=False))

# %%
# The parameters against a condition
# ----------------------------------
# The campaign's report (``results/campaign.md`` and ``campaign.html``) draws each parameter
# against each varied condition; here is its figure for the concentration.
import matplotlib.image
import matplotlib.pyplot as plt

png = sorted((work / "results" / "figures").glob("*concentration*.png"))[0]
fig, ax = plt.subplots(figsize=(9, 6))
ax.imshow(matplotlib.image.imread(png))
ax.set_axis_off()
