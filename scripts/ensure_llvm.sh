#!/usr/bin/env bash
# Make sure Dr.Jit's LLVM backend will find libLLVM >= 17.
# Dr.Jit 1.5 on libLLVM 14/15/16 aborts the process at the first float dr.minimum, so older versions do not count.
set -u
have_llvm() {
    if [ -n "${DRJIT_LIBLLVM_PATH:-}" ] && [ -e "$DRJIT_LIBLLVM_PATH" ]; then return 0; fi
    local f v
    for f in /usr/lib/x86_64-linux-gnu/libLLVM*.so* /usr/lib/aarch64-linux-gnu/libLLVM*.so* /usr/lib/libLLVM*.so*; do
        [ -e "$f" ] || continue
        v=$(basename "$f" | sed -n 's/^libLLVM-\{0,1\}\([0-9][0-9]*\).*/\1/p')
        if [ -n "$v" ] && [ "$v" -ge 17 ]; then return 0; fi
    done
    return 1
}
have_llvm && exit 0
if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "Installing libllvm19 (Dr.Jit's LLVM backend needs libLLVM >= 17) ..."
    apt-get update -qq && apt-get install -y -qq libllvm19 >/dev/null && have_llvm && exit 0
fi
echo "claybench needs libLLVM 17 or newer for Dr.Jit's LLVM backend (libLLVM 14-16 crash at the first float minimum):" >&2
echo "install it with your package manager (Debian/Ubuntu: 'apt-get install libllvm19'), or set DRJIT_LIBLLVM_PATH to it." >&2
exit 1
