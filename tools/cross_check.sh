#!/usr/bin/env bash
# Cross-build the core for Cortex-M0, Cortex-M3 and AVR with -Werror and
# check that the Cortex-M0 objects reference no soft-float routine.
# usage: cross_check.sh OUTDIR ARM_CC AVR_CC "FLAGS" SRC...
set -euo pipefail
out=$1 arm=$2 avr=$3 flags=$4
shift 4
status=0
need() {
    if ! command -v "$1" >/dev/null 2>&1; then
        if [ "${SCANRAY_REQUIRE_ALL:-0}" != "0" ] && [ -n "${SCANRAY_REQUIRE_ALL:-}" ]; then
            echo "cross: FAIL: $1 not found (SCANRAY_REQUIRE_ALL is set)"; exit 1
        fi
        echo "cross: SKIP $2: $1 not found"; return 1
    fi
}
build() { # name cc extra-flags
    local name=$1 cc=$2 extra=$3 dir="$out/$1"
    mkdir -p "$dir"
    for src in "${SRCS[@]}"; do
        # shellcheck disable=SC2086
        $cc $flags $extra -c "$src" -o "$dir/$(basename "${src%.c}").o"
    done
    echo "cross: $name: ${#SRCS[@]} files, warning-free"
}
SRCS=("$@")
if need "$arm" "cortex-m0/m3"; then
    build cortex-m0 "$arm" "-mcpu=cortex-m0 -mthumb"
    build cortex-m3 "$arm" "-mcpu=cortex-m3 -mthumb"
    bad=$(arm-none-eabi-nm -u "$out"/cortex-m0/*.o | grep -E '__aeabi_[fd]|__[a-z]+[sd]f[0-9]' || true)
    if [ -n "$bad" ]; then
        echo "cross: FAIL: cortex-m0 objects reference soft-float routines:"; echo "$bad"; status=1
    else
        echo "cross: cortex-m0: no soft-float references"
    fi
fi
if need "$avr" "avr"; then
    build atmega2560 "$avr" "-mmcu=atmega2560"
    # the simulator's larger limits on a 16-bit size_t: sr_scene.c's
    # compile-time checks on SR_SCENE_ARENA_MAX must hold there too
    build atmega2560-simcfg "$avr" "-mmcu=atmega2560 -DSR_CONFIG=\"sim_config.h\" -Isim"
fi
exit $status
