#!/usr/bin/env bash
# Regenerate the JSBSim flights in data/ (deterministic: the same files byte for byte).
#
#   scripts/flights/make-flights.sh            write data/jsbsim-*.csv and print their summary
#   scripts/flights/make-flights.sh --check    regenerate into a temporary directory and compare
#                                              with the committed files (exit 1 on a difference)
#   scripts/flights/make-flights.sh --validation [--check]
#                                              the same for the hold-out set, data/validation/
#                                              (flights the tuner never sees)
#
# The JSBSim Python package (which ships the aircraft models) is installed in a venv, by default
# /work/venv-jsbsim (override with JSBSIM_VENV). Its version is pinned: another JSBSim version
# flies the same script slightly differently.
set -euo pipefail

JSBSIM_VERSION=1.3.3
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${JSBSIM_VENV:-/work/venv-jsbsim}"

if [[ ! -x "$venv/bin/python" ]]; then
    python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import jsbsim, sys; sys.exit(jsbsim.__version__ != '$JSBSIM_VERSION')" 2>/dev/null; then
    "$venv/bin/pip" install --quiet "jsbsim==$JSBSIM_VERSION"
fi

set_name=training
data="$root/data"
names=(jsbsim-737-takeoff jsbsim-737-landing jsbsim-c172-turbulence
       jsbsim-737-approach-doublets jsbsim-f16-aggressive jsbsim-f16-split-s)
if [[ "${1:-}" == "--validation" ]]; then
    shift
    set_name=validation
    data="$root/data/validation"
    names=(jsbsim-737-rejected-takeoff jsbsim-c172-takeoff-crosswind jsbsim-737-go-around
           jsbsim-737-turns-turbulence jsbsim-c172-stall
           jsbsim-737-steep-turns jsbsim-c182-turns jsbsim-c172-severe-turbulence
           jsbsim-f16-turns jsbsim-t38-turns jsbsim-747-turns jsbsim-dhc6-doublets
           jsbsim-global5000-approach-doublets)
fi

if [[ "${1:-}" == "--check" ]]; then
    out="$(mktemp -d)"
    trap 'rm -rf "$out"' EXIT
    "$venv/bin/python" "$here/make_flights.py" --set "$set_name" --out "$out"
    status=0
    for n in "${names[@]}"; do
        if cmp -s "$out/$n.csv" "$data/$n.csv"; then
            echo "same: ${data#"$root/"}/$n.csv"
        else
            echo "DIFFERENT: ${data#"$root/"}/$n.csv" >&2
            status=1
        fi
    done
    exit $status
fi

"$venv/bin/python" "$here/make_flights.py" --set "$set_name" --out "$data"
files=()
for n in "${names[@]}"; do files+=("$data/$n.csv"); done
python3 "$here/check_flights.py" "${files[@]}"
