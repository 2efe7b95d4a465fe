#!/bin/sh
# qemu-system-arm with an exec trace of every translation block, one file per QEMU process, in
# $TACIT_TRACE_DIR (default: the current folder). Use as `tacit run ... --link qemu --qemu THIS`.
exec qemu-system-arm -d exec,nochain,in_asm -D "${TACIT_TRACE_DIR:-.}/trace-$$.log" "$@"
