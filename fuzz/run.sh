#!/usr/bin/env bash
# Bounded coverage-guided fuzzing of the Rust targets with libFuzzer
# (cargo-fuzz, nightly), keeping each target's corpus.
#
#   fuzz/run.sh [TARGET...]          # default: every target
#
# FUZZ_SECONDS   time per target (default 60)
# FUZZ_JOBS      targets fuzzed at once (default 1)
# FUZZ_MAX_LEN   largest input, bytes (default 1024)
# FUZZ_SANITIZER address (default) or none
#
# Each target starts from fuzz/corpus/<target> and fuzz/regressions/<target>
# and writes the inputs that find new coverage back into fuzz/corpus/<target>,
# which is then minimised (cargo fuzz cmin) so that what is checked in stays
# small. A failing input is saved in fuzz/artifacts/<target>/ and the script
# exits non-zero: add the input to fuzz/regressions/<target>/ with the fix.
# One line per target, with the executions run, goes to fuzz/artifacts/runs.log.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
cd "$root"

seconds="${FUZZ_SECONDS:-60}"
jobs="${FUZZ_JOBS:-1}"
max_len="${FUZZ_MAX_LEN:-1024}"
sanitizer="${FUZZ_SANITIZER:-address}"
all=(controller_step controller_new ffi_init)
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=("${all[@]}")

rustup toolchain list | grep -q '^nightly' || rustup toolchain install nightly --profile minimal
cargo fuzz --version >/dev/null 2>&1 || cargo install cargo-fuzz --locked

fuzz=(cargo +nightly fuzz)
opts=(--fuzz-dir fuzz --features libfuzzer -O -s "$sanitizer")
"${fuzz[@]}" build "${opts[@]}"
mkdir -p fuzz/artifacts

run_one() {
    local t="$1" log="fuzz/artifacts/$1.log"
    mkdir -p "fuzz/corpus/$t" "fuzz/regressions/$t" "fuzz/artifacts/$t"
    local status=0
    "${fuzz[@]}" run "${opts[@]}" "$t" "fuzz/corpus/$t" "fuzz/regressions/$t" -- \
        -max_total_time="$seconds" -max_len="$max_len" -print_final_stats=1 \
        -timeout=10 -rss_limit_mb=2048 -artifact_prefix="fuzz/artifacts/$t/" >"$log" 2>&1 || status=$?
    local execs
    execs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)"
    if [ "$status" -ne 0 ]; then
        echo "$(date -u +%FT%TZ) $t: FAILED after ${execs:-?} executions (see $log and fuzz/artifacts/$t/)" \
            | tee -a fuzz/artifacts/runs.log
        return 1
    fi
    "${fuzz[@]}" cmin "${opts[@]}" "$t" "fuzz/corpus/$t" -- -max_len="$max_len" >>"$log" 2>&1
    local files
    files="$(find "fuzz/corpus/$t" -type f | wc -l)"
    echo "$(date -u +%FT%TZ) $t: ${execs:-?} executions in ${seconds} s, no failure; corpus $files inputs" \
        | tee -a fuzz/artifacts/runs.log
}

failed=0
pids=()
for t in "${targets[@]}"; do
    run_one "$t" &
    pids+=($!)
    if [ ${#pids[@]} -ge "$jobs" ]; then
        wait "${pids[0]}" || failed=1
        pids=("${pids[@]:1}")
    fi
done
for p in "${pids[@]}"; do
    wait "$p" || failed=1
done
exit "$failed"
