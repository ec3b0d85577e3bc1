#!/usr/bin/env bash
# Scale test: a study of JOBS jobs (default 20,000; the documented long run is
# 1,000,000) in 1,000 cells on class C roads, run on all cores; prints jobs, wall time
# and peak resident memory, and fails above the 200 MB budget.
#   scripts/scale.sh            # CI's short run
#   scripts/scale.sh 1000000    # the long one (~2-4 min on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${1:-20000}
CELLS=1000
REPS=$(( (JOBS + CELLS - 1) / CELLS ))
BUDGET_MB=${SCALE_BUDGET_MB:-200}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
values=$(python3 -c "print(', '.join(f'{0.9 + 0.2 * k / ($CELLS - 1):.6f}' for k in range($CELLS)))")
cat > "$work/scale.toml" <<TOML
name = "scale"
description = "scale test: $CELLS cells x $REPS replicates"
seed = 1
replicates = $REPS
chunk_size = 2000
[base]
duration_s = 2.0
[base.road]
kind = "iso"
class = "C"
[[axis]]
path = "tyre_grip_scale"
values = [$values]
TOML
cargo build --release -q --workspace --bins
python3 - "$work" "$BUDGET_MB" "${CARGO_TARGET_DIR:-target}/release/rollsweep" <<'PY'
import resource, subprocess, sys, time, json
work, budget, binary = sys.argv[1], float(sys.argv[2]), sys.argv[3]
t0 = time.time()
subprocess.run([binary, "run", f"{work}/scale.toml", "--out", f"{work}/out", "--quiet"], check=True)
secs = time.time() - t0
rss_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
m = json.load(open(f"{work}/out/study.json"))
print(f"scale: {m['jobs']} jobs in {m['cells']} cells, {secs:.1f} s wall ({m['jobs'] / secs:.0f} jobs/s), peak RSS {rss_mb:.1f} MB (budget {budget:.0f} MB)")
sys.exit(0 if rss_mb <= budget else 1)
PY
