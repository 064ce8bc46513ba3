#!/usr/bin/env bash
# The outside check (VALIDATION D12): runs a truth scenario at three conditions with three seeds
# each, writes them as observations (the conditions' differences from the truth's own base, so
# the withheld effect is not among them) and diagnoses them against the model.
#
#   data/diagnose/outside/reproduce.sh elongated|cohesion [WORK_DIR]
#
# About 3 minutes for the truth's 9 piles and 33 minutes for the diagnosis's 160 from an empty
# store on 2 cores (session 16's host); a second truth reuses the stored piles.
set -euo pipefail
truth=${1:?"which truth: elongated or cohesion"}
here=$(cd "$(dirname "$0")" && pwd)
work=${2:-target/outside}
mkdir -p "$work/truth-$truth"
cargo build --release -p xtask
xtask=$(cargo metadata --format-version 1 --no-deps | sed -n 's/.*"target_directory":"\([^"]*\)".*/\1/p')/release/xtask
src="$here/truth-$truth.scenario.ron"

# The conditions, as an outside user writes them: the base funnel; the outlet 90 mm above a
# 120 mm plate; a 50 × 50 mm cylinder filled on the plate and lifted at 0.1 m/s.
variant() { # condition seed
    local text
    text=$(sed "s/seed: 1000,/seed: $2,/" "$src")
    case $1 in
        base) ;;
        high-wide) text=$(sed -e 's/outlet_height: 0.05,/outlet_height: 0.09,/' \
                -e 's/plate_diameter: 0.08,/plate_diameter: 0.12,/' \
                -e 's/centre: (0.0, 0.0, 0.115)/centre: (0.0, 0.0, 0.155)/' <<<"$text") ;;
        cylinder) text=$(perl -0pe 's/funnel: \(.*?\),\n\s*outlet_height: 0.05,/lifted_cylinder: (diameter: 0.05, height: 0.05, lift_speed: 0.1),/s;
                s/region: Disc\(centre: \(0.0, 0.0, 0.115\), radius: 0.03\)/region: Cylinder(x: 0.0, y: 0.0, radius: 0.019, z_min: 0.006, z_max: 0.048)/;
                s/max_time: 2.0/max_time: 3.0/' <<<"$text") ;;
    esac
    printf '%s\n' "$text"
}
results=()
for condition in base high-wide cylinder; do
    for seed in 1000 1001 1002; do
        file="$work/truth-$truth/$condition-$seed.ron"
        variant "$condition" "$seed" >"$file"
        out="$work/truth-$truth/runs/$condition-$seed"
        [[ -f $out/result.json ]] || "$xtask" run "$file" --threads 1 --out "$out" >/dev/null &
        while (( $(jobs -r | wc -l) >= 2 )); do wait -n; done
        results+=("$condition=$out")
    done
done
wait
"$xtask" observe "${results[@]}" --base "$work/truth-$truth/base-1000.ron" \
    --noise angle=1deg,height=1mm,base_radius=2mm,mass=0.1g,profile=1mm,discharge=5ms \
    --seed 8 --out "$work/truth-$truth/tests.ron"
"$xtask" diagnose "$work/truth-$truth/tests.ron" --config "$here/diagnose.ron" \
    --store "$work/store" --out "$work/diagnose-$truth"
