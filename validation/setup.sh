#!/usr/bin/env bash
# Install the peer codes the cross-code validation needs (idempotent).
#   - Debian packages `liggghts` (LIGGGHTS-PUBLIC 3.8.0) and `lammps` (7Jan2022)
#   - a virtual environment at target/peers/venv with the PyPI wheels (pinned:
#     the versions the cross-code results were made with)
#     `lammps` (22Jul2025 or newer: has the BPM package) and `mpich`.
# Prints the versions found. Downloads nothing but those packages.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${SHSDEM_PEERS_VENV:-$PWD/target/peers/venv}"

as_root() { if [ "$(id -u)" = 0 ]; then "$@"; else sudo -n "$@"; fi; }

need_apt=()
[ -x /usr/bin/liggghts ] || need_apt+=(liggghts)
[ -x /usr/bin/lmp ] || need_apt+=(lammps)
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "== apt-get install ${need_apt[*]}"
  as_root env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need_apt[@]}" >/dev/null
fi

if [ ! -x "$VENV/bin/lmp" ] || ! "$VENV/bin/python" -c 'import lammps, mpich' 2>/dev/null; then
  echo "== venv $VENV: pip install lammps mpich"
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q --disable-pip-version-check 'lammps==2025.7.22.4.0' 'mpich==5.0.2'
fi

echo "== peers"
echo "liggghts: $(dpkg-query -W -f='${Version}' liggghts) (/usr/bin/liggghts)"
echo "lammps (Debian): $(dpkg-query -W -f='${Version}' lammps) (/usr/bin/lmp)"
echo "lammps (venv): $("$VENV/bin/pip" show lammps 2>/dev/null | awk '/^Version/{print $2}') ($VENV/bin/lmp)"
echo "mpich (venv): $("$VENV/bin/pip" show mpich 2>/dev/null | awk '/^Version/{print $2}')"
