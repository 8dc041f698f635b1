# %% [markdown]
# # Tutorial 6: a large farm on a Dask cluster
#
# A lookup table is thousands of independent IPOPT solves (bins × strategies), chained in
# direction order for warm starts. `casadi-wake table` sends them to Dask: a `LocalCluster`
# by default, any scheduler address (`--scheduler tcp://host:8786`, or `tls://` with
# certificates), or a **scheduler file** (`--scheduler-file scheduler.json`, the convention
# of SLURM jobs started with `dask-mpi` or `dask scheduler --scheduler-file`).
#
# Here the cluster is an in-process `LocalCluster` on OS-chosen loopback ports (no fixed
# port, so nothing collides), and the command line connects to it through its scheduler
# file, exactly as it would to a cluster on an HPC machine. Quick mode: an 8 × 8 grid, six
# directions; `CASADI_WAKE_DOCS_FULL=1`: a 15 × 15 grid over 72 directions.

# %%
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
from dask.distributed import Client, LocalCluster

FULL = os.environ.get("CASADI_WAKE_DOCS_FULL") == "1"
ROWS = 15 if FULL else 8

# %% [markdown]
# ## The cluster and its scheduler file

# %%
work = Path(tempfile.mkdtemp())
cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                       scheduler_port=0, dashboard_address=None, host="127.0.0.1")
client = Client(cluster)
client.write_scheduler_file(str(work / "scheduler.json"))
print(client)

# %% [markdown]
# ## The table's configuration
#
# A square grid at 7 D with prescribed wake parameters (no SCADA needed), the deterministic
# table and a robust one over ±5° of direction uncertainty. From 25 turbines on, the NLP
# holds only the turbine pairs that can interact in the bin's direction sector, so the graph
# grows with the interacting pairs rather than N².

# %%
directions = "direction_step_deg = 5.0" if FULL else \
    "directions_deg = [260.0, 265.0, 270.0, 275.0, 280.0, 285.0]"
(work / "grid.toml").write_text(f"""seed = 0

[farm]
grid = {{ rows = {ROWS}, cols = {ROWS}, spacing_d = 7.0, diameter_m = 126.0 }}

[model]
power_exponent = 2.0

[data]
source = "prescribed"
kw = 0.05
sigma0 = 0.25

[bins]
speeds_ms = [8.0]
{directions}

[table]
strategies = ["a0_det", "a5_det"]
yaw_bounds_deg = [-25.0, 25.0]
yaw_error = "none"
""")

# %% [markdown]
# ## The command, on the cluster
#
# The command checks that the workers run its own casadi-wake version before any bin is
# solved, stores every finished bin at once (with the fingerprint of what determined it),
# and with `--resume` recomputes only what is missing after an interrupt.

# %%
out = work / "grid_table"
t0 = time.perf_counter()
run = subprocess.run([sys.executable, "-m", "casadi_wake", "-q", "table", "--config",
                      str(work / "grid.toml"), "--out", str(out), "--scheduler-file",
                      str(work / "scheduler.json")], capture_output=True, text=True)
print(run.stdout[-1500:], run.stderr[-1500:])
assert run.returncode == 0
print(f"{ROWS * ROWS} turbines: table in {time.perf_counter() - t0:.1f} s on 2 workers")

# %%
table = pd.read_csv(out / "table.csv")
per_bin = table.drop_duplicates(["strategy", "wind_direction_deg"])
per_bin.pivot_table(index="wind_direction_deg", columns="strategy",
                    values="expected_gain").mul(100).round(2)

# %% [markdown]
# The same command on a cluster started elsewhere needs only that cluster's scheduler file
# (or address); the results do not depend on the scheduler. Close the cluster:

# %%
client.close()
cluster.close()
