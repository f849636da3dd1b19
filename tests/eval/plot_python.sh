# Sourced by the eval tests that draw: sets py to a python3 that imports matplotlib, numpy and
# scipy, or fails. The Debian packages (deploy/install_deps.sh) go to /usr/bin/python3; a python3
# earlier on PATH (pyenv, venv) may not see them. SKYFORGE_PYTHON overrides.
py=""
for cand in ${SKYFORGE_PYTHON:-} /usr/bin/python3 python3; do
  if command -v "$cand" >/dev/null 2>&1 && "$cand" -c 'import matplotlib, numpy, scipy' >/dev/null 2>&1; then
    py="$cand"; break
  fi
done
[ -n "$py" ] || { echo "FAIL: python3 with matplotlib, numpy and scipy not found (python3-matplotlib python3-numpy python3-scipy): run deploy/install_deps.sh" >&2; exit 1; }
