#!/usr/bin/env bash
# Execute every notebook: py:percent -> ipynb -> papermill (-> nbval-lax in smoke mode).
# usage: notebooks/run_all.sh smoke|full [NN_name ...]
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-smoke}; shift || true
VENV=${VENV:-.venv}
out=build/notebooks; [ "$mode" = full ] && out=build/notebooks-full
mkdir -p "$out"
sel=("$@"); [ ${#sel[@]} -eq 0 ] && sel=($(cd notebooks && ls [0-9][0-9]_*.py | sed 's/\.py$//'))
# smoke: CI settings, figures to build/figures-smoke; full: publish to figures/ and
# notebooks/executed/ (needs make data)
args=(-p publish True); [ "$mode" = smoke ] && args=(-p smoke True)
executed=()
for name in "${sel[@]}"; do
  "$VENV/bin/jupytext" --quiet --to ipynb --set-kernel python3 -o "$out/$name.src.ipynb" "notebooks/$name.py"
  start=$(date +%s)
  # the kernel's own inline backend, so the executed notebooks keep their figures
  if ! env -u MPLBACKEND "$VENV/bin/papermill" --no-progress-bar "$out/$name.src.ipynb" "$out/$name.ipynb" \
       "${args[@]}" -k python3 --cwd notebooks 2> "$out/$name.log"; then
    tail -40 "$out/$name.log"; echo "notebook $name failed"; exit 1
  fi
  if grep -q "Passed unknown parameter\|Unable to parse line" "$out/$name.log"; then
    grep "Passed unknown parameter\|Unable to parse line" "$out/$name.log"; echo "notebook $name: parameter trouble"; exit 1
  fi
  echo "notebook $name: $(( $(date +%s) - start )) s"
  executed+=("$out/$name.ipynb")
  # full: the executed notebook, light enough to commit, for readers of the repository's page
  if [ "$mode" = full ]; then "$VENV/bin/python" notebooks/publish.py "$out/$name.ipynb" notebooks/executed; fi
done
if [ "$mode" = smoke ]; then
  MPLBACKEND=Agg "$VENV/bin/python" -m pytest --nbval-lax -q -o addopts="" -p no:cacheprovider "${executed[@]}"
fi
