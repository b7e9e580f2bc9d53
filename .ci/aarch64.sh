#!/usr/bin/env bash
# The Pi's build (issue 27): cross-builds botlab for aarch64-unknown-linux-gnu (the
# MBot's Raspberry Pi OS 64-bit), runs the library tests and a chosen set of integration
# tests under qemu's user-mode emulation, and checks that the aarch64 binary (NEON lanes)
# writes the same slam.tum, map.map and odometry.tum as the x86-64 one, byte for byte.
#
# Called by .ci/run after the x86-64 tests (which built target/release/botlab); runs on
# its own too (it builds the x86-64 binary if missing). Installs what it needs: CI runs
# as root. The kernel runs the aarch64 children that tests start (`CARGO_BIN_EXE_botlab`)
# only with qemu registered in binfmt_misc; without it those tests are not run and the
# step says so in its summary (the comparisons start the binary through `qemu-aarch64`
# explicitly, so the library tests and the comparisons still run).
#
# Options: --no-binfmt    do not use binfmt_misc (runs and reports as a machine without it)
#          --looper       also compare the Looper (minutes more under emulation)
set -euo pipefail
cd "$(dirname "$0")/.."

use_binfmt=1
looper=0
for a in "$@"; do
    case "$a" in
        --no-binfmt) use_binfmt=0 ;;
        --looper) looper=1 ;;
        *) echo "aarch64.sh: unknown option $a (known: --no-binfmt, --looper)" >&2; exit 2 ;;
    esac
done

target=aarch64-unknown-linux-gnu
sysroot=/usr/aarch64-linux-gnu
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64 -L $sysroot"
export CC_aarch64_unknown_linux_gnu=aarch64-linux-gnu-gcc
# Children started through binfmt_misc find the aarch64 loader and libc here.
export QEMU_LD_PREFIX=$sysroot
log=../shared/data/botlab/logs/drive_square_10mx10m_5cm.log
work=target/aarch64-check

# Integration tests run under emulation, chosen to fit CI's budget (README, "Running on
# the Pi", gives their times). Those in `spawning` start the built binary, and need
# binfmt_misc; the other test binaries (the Looper, the Dungeon, the Intel lab, seven
# smoke runs in determinism) take minutes each under qemu.
plain_tests=(hardware_codecs map_files replay_drive_square)
spawning_tests=(exit_codes)

# Wall and CPU seconds per phase (CPU: this shell's waited-for children, so the figure
# does not depend on what else the machine runs).
tick=$(getconf CLK_TCK)
cpu_s() { awk -v t="$tick" '{printf "%d", ($14 + $15 + $16 + $17) / t}' /proc/$$/stat; }
t0=$SECONDS
phase_wall=$SECONDS
phase_cpu=$(cpu_s)
timings=()
phase() { # NAME: ends the current phase, naming it
    local cpu
    cpu=$(cpu_s)
    timings+=("$(printf '%-24s %5d s wall %5d s cpu' "$1" $((SECONDS - phase_wall)) $((cpu - phase_cpu)))")
    phase_wall=$SECONDS
    phase_cpu=$cpu
}
step() { echo "== aarch64: $*"; }
step "machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"

# --- Install: the cross linker and libc, qemu, the Rust target ---
missing=()
command -v aarch64-linux-gnu-gcc >/dev/null || missing+=(gcc-aarch64-linux-gnu)
[ -e $sysroot/lib/libc.so ] || missing+=(libc6-dev-arm64-cross)
command -v qemu-aarch64 >/dev/null || missing+=(qemu-user)
[ -e /usr/lib/binfmt.d/qemu-aarch64.conf ] || missing+=(qemu-user-binfmt)
if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" != 0 ]; then
        echo "!! aarch64: FAIL: missing ${missing[*]}, and installing them needs root" \
            "(apt-get install ${missing[*]})" >&2
        exit 1
    fi
    step "installing ${missing[*]}"
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
if ! rustup target list --installed | grep -qx $target; then
    step "rustup target add $target"
    rustup target add $target
fi
phase install

# --- binfmt_misc: lets the kernel run aarch64 executables through qemu ---
binfmt=/proc/sys/fs/binfmt_misc
binfmt_note=""
if [ $use_binfmt = 0 ]; then
    binfmt_note="binfmt_misc not used (--no-binfmt)"
elif [ "$(id -u)" != 0 ] && [ ! -e $binfmt/qemu-aarch64 ]; then
    binfmt_note="not root: cannot register qemu-aarch64 in $binfmt"
else
    if [ ! -e $binfmt/register ]; then
        mount -t binfmt_misc binfmt_misc $binfmt 2>/dev/null ||
            binfmt_note="cannot mount binfmt_misc at $binfmt"
    fi
    if [ -z "$binfmt_note" ] && [ ! -e $binfmt/qemu-aarch64 ]; then
        grep -v '^#' /usr/lib/binfmt.d/qemu-aarch64.conf >$binfmt/register 2>/dev/null ||
            binfmt_note="cannot register qemu-aarch64 in $binfmt/register"
    fi
fi
phase binfmt

# --- Build: the release binary, the library's tests and the chosen test targets ---
test_args=(--lib)
for t in "${plain_tests[@]}" "${spawning_tests[@]}"; do test_args+=(--test "$t"); done
step "cargo build (release, $target)"
cargo build --release --target $target --bin botlab
bin=target/$target/release/botlab
# ELF machine 0xb7 (EM_AARCH64), little-endian, at byte 18.
[ "$(od -An -tx1 -j18 -N2 "$bin" | tr -d ' ')" = b700 ] || {
    echo "!! aarch64: FAIL: $bin is not an aarch64 executable" >&2
    exit 1
}
# The Pi's Raspberry Pi OS 64-bit (Bookworm) has glibc 2.36: a binary asking for a newer
# symbol version would not start there.
pi_glibc=2.36
glibc=$(aarch64-linux-gnu-objdump -T "$bin" | grep -o 'GLIBC_[0-9.]*' | sort -Vu | tail -1)
glibc=${glibc#GLIBC_}
if [ "$(printf '%s\n' "$glibc" $pi_glibc | sort -V | tail -1)" != $pi_glibc ]; then
    echo "!! aarch64: FAIL: $bin needs glibc $glibc; Raspberry Pi OS Bookworm has $pi_glibc" >&2
    exit 1
fi
step "$bin: $(du -m "$bin" | cut -f1) MB, needs glibc $glibc (the Pi has $pi_glibc)"
phase build-binary
step "cargo test --no-run (release, $target): the library's tests, ${plain_tests[*]} ${spawning_tests[*]}"
cargo test --release --target $target --no-run "${test_args[@]}"
phase build-tests

# Can the kernel run the binary as tests do (directly, without naming qemu)?
binfmt_ok=0
if [ -z "$binfmt_note" ]; then
    if out=$("$bin" --version 2>&1); then
        binfmt_ok=1
        step "binfmt_misc runs aarch64 executables: $out"
    else
        binfmt_note="the kernel does not run $bin ($binfmt/qemu-aarch64 missing or disabled)"
    fi
fi
if [ $binfmt_ok = 0 ]; then
    echo "!! aarch64: $binfmt_note: the integration tests that start the built binary" \
        "cannot run (${spawning_tests[*]}); running the rest" >&2
fi

# --- Tests under emulation ---
tests_log=$work/tests.log
mkdir -p $work
failures=()
run_tests() { # LABEL, then cargo test arguments: a failure is counted, the step goes on
    local label=$1
    shift
    cargo test --release --target $target --no-fail-fast "$@" 2>&1 | tee -a "$tests_log" ||
        failures+=("$label tests failed under emulation")
}
: >"$tests_log"
step "library tests under qemu"
run_tests library --lib
phase tests-library
ran=("${plain_tests[@]}")
[ $binfmt_ok = 1 ] && ran+=("${spawning_tests[@]}")
step "integration tests under qemu: ${ran[*]}"
run_args=()
for t in "${ran[@]}"; do run_args+=(--test "$t"); done
run_tests integration "${run_args[@]}"
phase tests-integration
# Summed over the binaries' "test result: ok. P passed; F failed; ..." lines.
results=$(grep -o 'test result: [A-Za-z]*\. [0-9]* passed; [0-9]* failed' "$tests_log" || true)
binaries=$(grep -c . <<<"$results" || true)
passed=$(awk '{s += $4} END {print s + 0}' <<<"$results")
failed=$(awk '{s += $6} END {print s + 0}' <<<"$results")

# --- The same outputs from both builds ---
if [ ! -x target/release/botlab ]; then
    step "building the x86-64 release binary"
    cargo build --release --bin botlab
fi
[ -f "$log" ] || {
    echo "!! aarch64: FAIL: reference data missing: $log (CI lays ../shared/data beside the checkout)" >&2
    exit 1
}
phase build-x86-64
# Each run: NAME and the botlab arguments (both builds get the same seed and threads).
runs=("smoke|run scenarios/smoke.ron --seed 7"
    "drive_square|replay $log --seed 1")
[ $looper = 1 ] && runs+=("looper|run scenarios/looper.ron --seed 1")
md5s=()
for r in "${runs[@]}"; do
    name=${r%%|*}
    read -r -a args <<<"${r#*|}"
    for arch in x86_64 aarch64; do
        out=$work/$arch/$name
        rm -rf "$out"
        mkdir -p "$work/$arch"
        if [ $arch = x86_64 ]; then
            run=(target/release/botlab)
        else
            run=(qemu-aarch64 -L $sysroot "$bin")
        fi
        rc=0
        "${run[@]}" "${args[@]}" --threads 2 --quiet --out "$out" >"$out.stdout" 2>&1 || rc=$?
        if [ $rc != 0 ]; then
            cat "$out.stdout" >&2
            failures+=("$name: the $arch build's run failed (exit $rc)")
        fi
    done
    phase "compare-$name"
    for f in slam.tum map.map odometry.tum; do
        a=$(md5sum <"$work/x86_64/$name/$f" | cut -d' ' -f1) || a=missing
        b=$(md5sum <"$work/aarch64/$name/$f" | cut -d' ' -f1) || b=missing
        verdict=same
        [ "$a" = "$b" ] && [ "$a" != missing ] || {
            verdict=DIFFERENT
            failures+=("$name/$f differs between the builds: x86-64 $a, aarch64 $b")
        }
        md5s+=("$(printf '%-13s %-13s x86-64 %s  aarch64 %s  %s' "$name" "$f" "$a" "$b" "$verdict")")
    done
done

echo "== aarch64 summary"
for t in "${timings[@]}"; do echo "   $t"; done
echo "   total $((SECONDS - t0)) s wall"
echo "   tests under emulation: $passed passed, $failed failed in $binaries test binaries (library + ${ran[*]})"
for m in "${md5s[@]}"; do echo "   md5 $m"; done
if [ $binfmt_ok = 0 ]; then
    echo "!! NOT RUN: ${spawning_tests[*]} ($binfmt_note); the aarch64 children these tests start need qemu-aarch64 in binfmt_misc"
fi
if [ ${#failures[@]} -gt 0 ]; then
    for f in "${failures[@]}"; do echo "!! FAIL: $f"; done
    exit 1
fi
echo "   outputs: aarch64 and x86-64 byte-identical (${#runs[@]} runs, 3 files each)"
