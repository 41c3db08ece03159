#!/usr/bin/env bash
# The long fuzz runs of README.md, one target after another on one core:
#   fuzz/long-run.sh OUT TARGET:RSS_MB:MALLOC_MB ...
# e.g. fuzz/long-run.sh /tmp/fuzz decoder:512:64 checkpoint:2048:512 (two such loops use two cores).
# Each target runs from its committed seeds (read only) into OUT/corpus/TARGET for 1,000,000
# executions or 30 minutes, whichever comes first, with its dictionary where there is one; its log
# is OUT/TARGET.log, and a line "TARGET rc wall executions coverage peak-RSS" goes to
# OUT/summary.txt. A crash leaves its input under fuzz/artifacts/TARGET/ and rc != 0.
set -uo pipefail
[ $# -ge 2 ] || { sed -n 2,9p "$0" >&2; exit 2; }
out="$(realpath -m "$1")"
shift
cd "$(dirname "${BASH_SOURCE[0]}")"
mkdir -p "$out"
for spec in "$@"; do
    IFS=: read -r target rss malloc <<<"$spec"
    mkdir -p "$out/corpus/$target"
    dict=()
    [ -f "dict/$target.dict" ] && dict=("-dict=dict/$target.dict")
    log="$out/$target.log"
    start=$SECONDS
    nice cargo +nightly fuzz run "$target" "$out/corpus/$target" "corpus/$target" -- \
        -runs=1000000 -max_total_time=1800 -rss_limit_mb="$rss" -malloc_limit_mb="$malloc" \
        -print_final_stats=1 "${dict[@]}" >"$log" 2>&1
    rc=$?
    stat() { grep -o "stat::$1: *[0-9]*" "$log" | grep -o '[0-9]*$'; }
    cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -n 1 | grep -oE '[0-9]+')
    echo "$target rc=$rc wall=$((SECONDS - start))s executions=$(stat number_of_executed_units) cov=$cov peak_rss=$(stat peak_rss_mb)MB" |
        tee -a "$out/summary.txt"
done
