#!/usr/bin/env bash
# Re-runs the `motiond tune` command that produced the default washout preset (`motiond-2`,
# README.md "The washout's presets and the default") and compares its parameters with the
# committed output, config/presets/motiond-2.toml. The search is deterministic for a given
# seed, job count (here 2) and tuner: the parameters must come out identical, bit for bit.
# Only the comment lines (wall time, evaluations per second) may differ.
#
# The tuner of record is the one of commit 9eb9fd5. The next commit changed the feasibility
# stage's fallback (legs braked one by one now keep the pose inside Table I's translational
# acceleration). That changes no replay of an accepted candidate (a candidate with a fallback
# step is rejected), so it moves the default nowhere: the replays of every flight in data/
# and data/validation/ are byte-identical across it. It does change the values the search
# gives the rejected candidates (by their steps past a limit), which it ranks, so today's
# tuner walks another path from motiond-1 (J 2.666 against 2.628 after 1512 evaluations).
# So the script builds the tuner of record in a git worktree (≈ 2 min) and runs that one;
# then it replays every flight with today's build and the preset, and checks that no step
# passes a limit.
#
#   scripts/reproduce-default.sh            # ≈ 8 min on 2 idle cores (build + 1500 evaluations)
#   TUNER=path/to/motiond-of-9eb9fd5 scripts/reproduce-default.sh   # skip the build
set -euo pipefail
cd "$(dirname "$0")/.."
record=9eb9fd5
work="$(mktemp -d)"
tuner="${TUNER:-}"
if [[ -z "$tuner" ]]; then
    git worktree add --detach "$work/src" "$record" >/dev/null
    trap 'git worktree remove --force "$work/src" >/dev/null 2>&1 || true' EXIT
    (cd "$work/src" && CARGO_TARGET_DIR="$work/target" cargo build --release -p motiond)
    tuner="$work/target/release/motiond"
fi
out="$work/motiond-2.toml"
"$tuner" tune \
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
# Today's build: the preset replays every flight without a step past a limit.
motiond="${MOTIOND:-target/release/motiond}"
if [[ ! -x "$motiond" ]]; then
    cargo build --release -p motiond
fi
for flight in data/jsbsim-*.csv data/validation/*.csv; do
    line="$("$motiond" replay --input "$flight" --output /dev/null --summary | grep '^violations:')" || {
        echo "$flight: the replay with today's build failed or printed no violations line" >&2
        exit 1
    }
    if [[ "$line" != "violations: predicted limits 0, length range 0, acceleration 0, velocity 0, angle range 0, output limiter 0, feasibility fallback 0, tilt rate 0" ]]; then
        echo "$flight with today's build: $line" >&2
        exit 1
    fi
done
echo "today's build ($motiond): every flight of data/ and data/validation/ without a step past a limit"
