#!/bin/bash
# Compares clump binaries on one `clump bench` system in rotated rounds: on a shared machine
# whose speed drifts by a third within an hour, only runs taken turn about mean anything.
#
#   benches/compare.sh ROUNDS SYSTEM BINARY...    e.g. benches/compare.sh 6 3d-elastic-phi0.3 old/clump new/clump
#
# Each round runs every binary once (`BINARY bench --only SYSTEM`, pinned to core $CORE, 1 by
# default), starting one further along each round, 2 s apart. $COLLISIONS_PER_PARTICLE, if set,
# is passed on. Prints per binary the median and best collisions/s, the median of its value over
# the round's mean, and in how many rounds it was the fastest. SYSTEM must name one system (the
# text `clump bench --only` matches), the binaries' paths must differ and hold no spaces.
set -euo pipefail
if [ $# -lt 3 ]; then
    sed -n '2,10p' "$0" >&2
    exit 2
fi
rounds=$1 system=$2
shift 2
binaries=("$@")
if [ "$(printf '%s\n' "${binaries[@]}" | sort | uniq -d)" ]; then
    echo "compare.sh: a binary is named twice" >&2
    exit 2
fi
results=$(mktemp)
trap 'rm -f "$results"' EXIT
for ((round = 0; round < rounds; round++)); do
    for ((k = 0; k < ${#binaries[@]}; k++)); do
        binary=${binaries[$(((k + round) % ${#binaries[@]}))]}
        rows=$(taskset -c "${CORE:-1}" "$binary" bench --only "$system" \
            ${COLLISIONS_PER_PARTICLE:+--collisions-per-particle "$COLLISIONS_PER_PARTICLE"} |
            awk 'NR > 1 { print $3 }')
        if [ "$(printf '%s\n' "$rows" | grep -c .)" != 1 ]; then
            echo "compare.sh: '$system' does not name exactly one system of $binary bench" >&2
            exit 1
        fi
        echo "$round $binary $rows" >>"$results"
        sleep 2
    done
done
python3 - "$results" <<'PY'
import collections, statistics, sys
rounds = collections.defaultdict(dict)
for line in open(sys.argv[1]):
    r, binary, value = line.split()
    rounds[int(r)][binary] = float(value)
for binary in sorted({b for d in rounds.values() for b in d}):
    values = [d[binary] for d in rounds.values()]
    relative = [d[binary] / statistics.mean(d.values()) for d in rounds.values()]
    wins = sum(d[binary] == max(d.values()) for d in rounds.values())
    print(f"{binary:32s} median {statistics.median(values):.3e} best {max(values):.3e} "
          f"relative {statistics.median(relative):.4f} fastest {wins}/{len(rounds)}")
PY
