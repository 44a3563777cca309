#!/usr/bin/env bash
# Installs what EC Studio needs and is missing, idempotently, on Debian/Ubuntu:
#   - apt packages (compiler bits, fonts for plots, Python for the MuJoCo wheel and the mcap reader,
#     Mesa's Vulkan drivers — lavapipe renders the cameras on the CPU where there is no GPU —,
#     OpenCV with clang for its Rust bindings: SIFT for the visual alignment);
#   - MuJoCo 3.17.0 from the PyPI wheel into .deps/mujoco (git-ignored);
#   - a Python venv in .deps/venv with the PyPI `mcap` reader (an independent reader for tests);
#   - the browser app: Node (apt when missing; Vite 8 needs 20.19+), its npm packages (`npm ci`
#     from the committed lock files, in web/ and tests/browser/), and its build into web/dist;
#     Debian's Chromium for the browser test.
# Runs as root or through sudo. Safe to run again: each step checks before it acts.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
deps="$root/.deps"
MUJOCO_VERSION=3.17.0
MCAP_PY_VERSION=1.6.0

say() { printf '\033[1msetup:\033[0m %s\n' "$*" >&2; }
as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

# --- apt ---------------------------------------------------------------------------------------
apt_pkgs=(pkg-config gcc g++ unzip python3 python3-venv python3-pip libfontconfig1-dev
  libfreetype-dev fonts-dejavu-core mesa-vulkan-drivers libvulkan1 libopencv-dev clang libclang-dev
  chromium)
command -v node >/dev/null || apt_pkgs+=(nodejs)
command -v npm >/dev/null || apt_pkgs+=(npm)
missing=()
for p in "${apt_pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  say "installing apt packages: ${missing[*]}"
  as_root apt-get update -qq
  DEBIAN_FRONTEND=noninteractive as_root apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

command -v cargo >/dev/null || { say "cargo not found: install the Rust toolchain (rustup) first"; exit 1; }
rustup component list --installed 2>/dev/null | grep -q '^clippy' || rustup component add clippy rustfmt >/dev/null 2>&1 || true

py=python3
# --- MuJoCo from the PyPI wheel ----------------------------------------------------------------
lib="$deps/mujoco/lib"
if [ ! -f "$lib/libmujoco.so.$MUJOCO_VERSION" ] || [ ! -f "$deps/mujoco/include/mujoco/mujoco.h" ]; then
  say "fetching MuJoCo $MUJOCO_VERSION (PyPI wheel)"
  tmp=$(mktemp -d)
  $py -m pip download -q --no-deps --only-binary=:all: --platform "manylinux_2_28_$(uname -m)" \
    --python-version 3.12 "mujoco==$MUJOCO_VERSION" -d "$tmp"
  whl=$(ls "$tmp"/mujoco-*.whl)
  mkdir -p "$lib" "$deps/mujoco/include"
  unzip -q -o -j "$whl" "mujoco/libmujoco.so.$MUJOCO_VERSION" -d "$lib"
  unzip -q -o "$whl" 'mujoco/include/*' -d "$tmp/x"
  cp -r "$tmp/x/mujoco/include/." "$deps/mujoco/include/"
  rm -rf "$tmp"
fi
ln -sf "libmujoco.so.$MUJOCO_VERSION" "$lib/libmujoco.so"

# --- Python venv with the independent MCAP reader -----------------------------------------------
venv="$deps/venv"
if ! "$venv/bin/python" -c "import mcap" >/dev/null 2>&1; then
  say "creating $venv with mcap==$MCAP_PY_VERSION"
  $py -m venv "$venv"
  "$venv/bin/pip" install -q "mcap==$MCAP_PY_VERSION"
fi
# --- the browser app -----------------------------------------------------------------------------
node_ok=$(node -e 'const [a,b]=process.versions.node.split(".").map(Number); console.log(a>20||(a===20&&b>=19)?1:0)')
if [ "$node_ok" != 1 ]; then
  say "Node $(node --version) is too old for the browser app's build (Vite 8 needs 20.19 or newer): install a newer Node and run this again"
  exit 1
fi
# `npm ci` from the committed lock file, again only when the lock file changed.
npm_ci() {
  local dir="$root/$1" stamp="$root/$1/node_modules/.ec-studio-lock.sha256" want
  want=$(sha256sum "$dir/package-lock.json" | cut -d' ' -f1)
  if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
    say "installing the npm packages of $1 (npm ci)"
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
    echo "$want" >"$stamp"
  fi
}
npm_ci web
npm_ci tests/browser
# The build, when anything it is made from is newer than it.
dist="$root/web/dist/index.html"
if [ ! -f "$dist" ] || [ -n "$(find "$root/web/src" "$root/web/index.html" "$root/web/vite.config.ts" \
    "$root/web/package-lock.json" -newer "$dist" -print -quit)" ]; then
  say "building the browser app (web/dist)"
  (cd "$root/web" && npm run --silent build >/dev/null)
fi
say "ready (MuJoCo $MUJOCO_VERSION in $lib; the browser app in web/dist)"
