#!/usr/bin/env bash
# Bounded coverage-guided fuzzing of every target, keeping each corpus.
#
#   fuzz/run.sh [TARGET...]          # default: every target
#
# Rust targets (libFuzzer through cargo-fuzz, nightly; both are installed if
# missing): controller_step, controller_new, ffi_init.
# Python targets (atheris, in the Python $PY): scenario_bytes, scenario_toml.
#
# FUZZ_SECONDS   time per target (default 60)
# FUZZ_JOBS      targets fuzzed at once (default 1)
# FUZZ_SANITIZER address (default) or none, for the Rust targets
# PY             the Python with omnictrl and atheris (default .venv/bin/python)
#
# Each target starts from fuzz/corpus/<target> and fuzz/regressions/<target>,
# writes the inputs that reach new code back into fuzz/corpus/<target>, which
# is then minimised (libFuzzer's merge: the fewest inputs reaching the same
# edges) so that what is checked in stays small. A failing input is saved in fuzz/artifacts/<target>/
# and the script exits non-zero: fix the code at fault and add the input to
# fuzz/regressions/<target>/. One line per target, with the executions run,
# is appended to fuzz/artifacts/runs.log.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
cd "$root"

seconds="${FUZZ_SECONDS:-60}"
jobs="${FUZZ_JOBS:-1}"
sanitizer="${FUZZ_SANITIZER:-address}"
py="${PY:-.venv/bin/python}"
rust_targets=(controller_step controller_new ffi_init)
python_targets=(scenario_bytes scenario_toml)
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=("${rust_targets[@]}" "${python_targets[@]}")

fuzz=(cargo +nightly fuzz)
host="$(rustc -vV | sed -n 's/^host: //p')"
opts=(--fuzz-dir fuzz --features libfuzzer -O -s "$sanitizer")
is_rust() { [[ " ${rust_targets[*]} " == *" $1 "* ]]; }
is_python() { [[ " ${python_targets[*]} " == *" $1 "* ]]; }

need_rust=0
for t in "${targets[@]}"; do
    if is_rust "$t"; then
        need_rust=1
    elif ! is_python "$t"; then
        echo "unknown target $t (targets: ${rust_targets[*]} ${python_targets[*]})" >&2
        exit 2
    fi
done
if [ "$need_rust" -eq 1 ]; then
    rustup toolchain list | grep -q '^nightly' || rustup toolchain install nightly --profile minimal
    cargo fuzz --version >/dev/null 2>&1 || cargo install cargo-fuzz --locked
    "${fuzz[@]}" build "${opts[@]}"
fi
mkdir -p fuzz/artifacts

# Libfuzzer options common to both kinds of target.
common=(-max_total_time="$seconds" -print_final_stats=1 -timeout=20 -rss_limit_mb=4096)

run_one() {
    local t="$1" log="fuzz/artifacts/$1.log" status=0
    mkdir -p "fuzz/corpus/$t" "fuzz/regressions/$t" "fuzz/artifacts/$t"
    if is_rust "$t"; then
        "${fuzz[@]}" run "${opts[@]}" "$t" "fuzz/corpus/$t" "fuzz/regressions/$t" -- \
            "${common[@]}" -max_len=1024 -artifact_prefix="fuzz/artifacts/$t/" >"$log" 2>&1 || status=$?
    else
        if [ "$t" = scenario_bytes ] && [ -z "$(ls -A "fuzz/corpus/$t")" ]; then
            cp python/omnictrl/scenarios/*.toml "fuzz/corpus/$t/"
        fi
        "$py" fuzz/scenario_fuzz.py "$t" "fuzz/corpus/$t" "fuzz/regressions/$t" \
            "${common[@]}" -max_len=4096 -artifact_prefix="fuzz/artifacts/$t/" >"$log" 2>&1 || status=$?
    fi
    local execs
    execs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1 || true)"
    if [ "$status" -ne 0 ]; then
        echo "$(date -u +%FT%TZ) $t: FAILED after ${execs:-?} executions (see $log and fuzz/artifacts/$t/)" \
            | tee -a fuzz/artifacts/runs.log
        return 1
    fi
    # Minimise: the fewest inputs that reach every edge the corpus reaches
    # (hit counts and comparison operands ignored, which keeps it small).
    local merged="fuzz/artifacts/$t/merged"
    rm -rf "$merged" && mkdir -p "$merged"
    if is_rust "$t"; then
        "fuzz/target/$host/release/$t" -set_cover_merge=1 -use_counters=0 -use_cmp=0 -max_len=1024 \
            "$merged" "fuzz/corpus/$t" >>"$log" 2>&1
    else
        "$py" fuzz/scenario_fuzz.py "$t" -merge=1 "$merged" "fuzz/corpus/$t" >>"$log" 2>&1
    fi
    if [ -n "$(ls -A "$merged")" ]; then
        rm -rf "fuzz/corpus/$t" && mv "$merged" "fuzz/corpus/$t"
    else
        echo "$t: the merge kept nothing; the corpus is left as it was" >>"$log"
    fi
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
