#!/usr/bin/env bash
# Make sure a Rust toolchain (cargo, rustc >= 1.88, rustfmt) is on PATH; install it with rustup
# into ~/.cargo when missing (needs curl or wget, and a C compiler/linker: apt build-essential).
# Source it: `. scripts/ensure_rust.sh`.
if [ -f "$HOME/.cargo/env" ]; then . "$HOME/.cargo/env"; fi
if ! command -v cc >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq build-essential curl pkg-config >/dev/null
fi
need_install=0
if ! command -v cargo >/dev/null 2>&1; then
  need_install=1
else
  v="$(rustc --version | awk '{print $2}')"
  minor="$(echo "$v" | cut -d. -f2)"
  if [ "${minor:-0}" -lt 88 ]; then need_install=1; fi
fi
if [ "$need_install" = 1 ]; then
  if command -v rustup >/dev/null 2>&1; then
    rustup toolchain install stable --profile minimal -c rustfmt >/dev/null && rustup default stable >/dev/null
  else
    if command -v curl >/dev/null 2>&1; then
      curl --proto '=https' --tlsv1.2 -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal -c rustfmt >/dev/null
    else
      wget -qO- https://sh.rustup.rs | sh -s -- -y --profile minimal -c rustfmt >/dev/null
    fi
    . "$HOME/.cargo/env"
  fi
fi
if ! cargo fmt --version >/dev/null 2>&1 && command -v rustup >/dev/null 2>&1; then
  rustup component add rustfmt >/dev/null
fi
