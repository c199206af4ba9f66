# Set-up shared by scripts/main.sh and scripts/test.sh; source it, do not run it.
#
# Installs what the project needs and nothing it already has: Debian's Mesa packages and Chromium
# (as root, only when missing), a virtual environment in .venv, the Python dependencies (again only
# when pyproject.toml changed since the last install) and web/'s npm packages (when the lock
# changed). Exports what the real drivers need.

set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

say() { echo "shadeonce setup: $*" >&2; }

# Mesa's llvmpipe (OSMesa, for GLSL and ARB programs) and lavapipe (Vulkan, for WGSL through wgpu);
# SPIRV-Cross (HLSL's SPIR-V to GLSL ES, a strict reader of its cbuffer packing; and SPIR-V back to
# GLSL for the vertex check's transform feedback), Node.js (runs the generated NAME.host.js in the
# tests), EGL (bench on a GPU, or Mesa's software device), GFXReconstruct (captures the SPIR-V naga
# hands lavapipe, for WGSL's counts: backends/naga_spirv.py); python3 and its venv module when a
# fresh machine lacks them
debian_packages=(libosmesa6 mesa-vulkan-drivers spirv-cross nodejs libegl-mesa0 gfxreconstruct)
if ! command -v python3 >/dev/null 2>&1; then
    debian_packages+=(python3 python3-venv)
elif ! python3 -c 'import ensurepip, venv' >/dev/null 2>&1; then
    debian_packages+=(python3-venv)
fi
# the browser tests: headless Chromium (WebGPU and WebGL2 on SwiftShader), and npm for the pinned
# npm packages in web/ (three.js, Dawn's webgpu for node); an npm from elsewhere is kept
debian_packages+=(chromium)
command -v npm >/dev/null 2>&1 || debian_packages+=(npm)
missing=()
for package in "${debian_packages[@]}"; do
    dpkg -s "$package" >/dev/null 2>&1 || missing+=("$package")
done
if ((${#missing[@]})); then
    if [[ $(id -u) -eq 0 ]]; then
        say "installing Debian packages: ${missing[*]}"
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -q </dev/null >&2
        apt-get install -y -q --no-install-recommends "${missing[@]}" </dev/null >&2
    else
        say "missing Debian packages ${missing[*]}: run as root, or: sudo apt-get install -y ${missing[*]}"
        exit 1
    fi
fi

if ! python3 -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
    say "Python >= 3.11 is needed, python3 is $(python3 -V 2>&1)"
    exit 1
fi

if [[ ! -x .venv/bin/python ]]; then
    say "creating .venv"
    python3 -m venv .venv
fi
stamp=.venv/.shadeonce-installed
wanted=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [[ ! -f $stamp || $(cat "$stamp") != "$wanted" ]]; then
    say "installing the Python dependencies into .venv"
    .venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test]' </dev/null >&2
    echo "$wanted" >"$stamp"
fi

# web/node_modules from web/package-lock.json, again only when the lock changed since the last install
web_stamp=web/node_modules/.shadeonce-installed
web_wanted=$(sha256sum web/package-lock.json | cut -d' ' -f1)
if [[ ! -f $web_stamp || $(cat "$web_stamp") != "$web_wanted" ]]; then
    say "installing the npm packages of web/package-lock.json into web/node_modules"
    (cd web && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error </dev/null >&2)
    echo "$web_wanted" >"$web_stamp"
fi

# wgpu's Vulkan loader wants a private runtime folder; PyOpenGL must pick OSMesa before import
if [[ -z ${XDG_RUNTIME_DIR:-} || ! -w ${XDG_RUNTIME_DIR:-/nonexistent} ]]; then
    export XDG_RUNTIME_DIR="${TMPDIR:-/tmp}/shadeonce-xdg-$(id -u)"
    mkdir -p "$XDG_RUNTIME_DIR"
    chmod 700 "$XDG_RUNTIME_DIR"
fi
export PYOPENGL_PLATFORM=osmesa
