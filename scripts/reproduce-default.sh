#!/usr/bin/env bash
# Re-runs the `motiond tune` command that produced the default washout preset (`motiond-2`,
# README.md "The washout's presets and the default") and compares its parameters with the
# committed output, config/presets/motiond-2.toml. The search is deterministic for a given
# seed and job count (here 2): the parameters must come out identical, bit for bit. Only the
# comment lines (wall time, evaluations per second) may differ.
#
#   scripts/reproduce-default.sh            # ≈ 6 min on 2 idle cores (1500 evaluations)
#   MOTIOND=path/to/motiond scripts/reproduce-default.sh
set -euo pipefail
cd "$(dirname "$0")/.."
motiond="${MOTIOND:-target/release/motiond}"
if [[ ! -x "$motiond" ]]; then
    cargo build --release -p motiond
fi
out="$(mktemp -d)/motiond-2.toml"
"$motiond" tune \
    --flight data/jsbsim-737-doublets.csv \
    --flight data/jsbsim-737-approach-doublets.csv \
    --flight data/jsbsim-737-takeoff.csv \
    --flight data/jsbsim-737-landing.csv \
    --flight data/jsbsim-c172-turbulence.csv \
    --flight data/jsbsim-f16-aggressive.csv \
    --flight data/jsbsim-f16-split-s.csv \
    --holdout data/validation/jsbsim-737-go-around.csv \
    --holdout data/validation/jsbsim-737-rejected-takeoff.csv \
    --holdout data/validation/jsbsim-737-turns-turbulence.csv \
    --holdout data/validation/jsbsim-c172-stall.csv \
    --holdout data/validation/jsbsim-c172-takeoff-crosswind.csv \
    --from motiond-1 --evaluations 1500 --seed 1 --jobs 2 --weight gain=6,range=2 --out "$out"
if diff <(grep -v '^#' config/presets/motiond-2.toml) <(grep -v '^#' "$out"); then
    echo "reproduced: $out has the parameters of config/presets/motiond-2.toml"
else
    echo "NOT reproduced: $out differs from config/presets/motiond-2.toml (above)" >&2
    exit 1
fi
