#!/usr/bin/env bash
# Install antpoint as a user would: build the wheel, install it without extras into a fresh
# virtual environment (its dependencies from PyPI), and run the command line there.
set -euo pipefail
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 -m maturin build --release --quiet --out "$work/wheels"
python3 -m venv "$work/venv"
"$work/venv/bin/python" -m pip install --quiet "$work"/wheels/antpoint-*.whl
repo=$(pwd)
cd "$work"  # away from the source tree, so that only the installed package can be imported
"$work/venv/bin/antpoint" --version
"$work/venv/bin/antpoint" simulate --preset antenna --duration 0.01 --json > simulate.json
"$work/venv/bin/python" -c "import json; d = json.load(open('simulate.json')); assert d['status'] == 'ok', d; print('wheel: simulate --json ok, total axis error', d['total_arcsec'], 'arcsec')"
# A checkpoint loads for prediction without torch: a tiny model trained where torch is (the
# development install), then predict and report in the bare venv, which has no torch.
if "$work/venv/bin/python" -c "import torch" 2>/dev/null; then
    echo "wheel: torch is importable in the bare venv; the no-torch check proves nothing" >&2
    exit 1
fi
quietly() { "$@" > "$work/step.log" 2>&1 || { cat "$work/step.log" >&2; exit 1; }; }
quietly python3 -m antpoint dataset build --spec paper --scale 0.003 --out "$work/tiny.h5"
# With --experts, so that the per-kind experts' numpy path runs without torch too.
quietly python3 -m antpoint train --dataset "$work/tiny.h5" --out "$work/tiny.pt" --epochs 3 --experts
"$work/venv/bin/antpoint" simulate --preset antenna --fault outer --defect-width-mm 2 \
    --defect-depth-mm 1 --duration 1 --out rec.h5 > /dev/null
"$work/venv/bin/antpoint" predict --model "$work/tiny.pt" rec.h5 --rpm 300 --json > predict.json
"$work/venv/bin/antpoint" report --model "$work/tiny.pt" rec.h5 --rpm 300 --out report.html > /dev/null
# The kind given: the outer expert alone, read without torch (this tiny model's experts have
# too few calibration cases for an interval of their own).
"$work/venv/bin/antpoint" predict --model "$work/tiny.pt" rec.h5 --rpm 300 --kind outer --json > given.json 2> /dev/null
"$work/venv/bin/python" -c "import json; d = json.load(open('given.json')); assert d['fault']['kind_given'] == 'outer' and (d['calibration'] is None or 'outer expert' in d['calibration']['calibrated_for']), d; print('wheel: predict --kind outer without torch ok, axis error', d['axis_error_arcsec']['median'], 'arcsec, interval', d['axis_error_arcsec']['interval_90'])"
"$work/venv/bin/python" -c "import json; d = json.load(open('predict.json')); print('wheel: predict --json without torch ok (a model with experts), axis error', d['axis_error_arcsec']['median'], 'arcsec, kind', d['fault']['kind'], '; report', __import__('os').path.getsize('report.html'), 'bytes')"
# With --race, on the synthetic dataset whose races a race network learns (tests/ml_fixtures.py;
# on tiny.h5 training would leave it out), so that its numpy path runs without torch too.
quietly python3 -c "import sys, pathlib; sys.path.insert(0, '$repo/tests'); from ml_fixtures import write_kind_dataset; write_kind_dataset(pathlib.Path('$work/k600.h5'), n=600)"
quietly python3 -m antpoint train --dataset "$work/k600.h5" --out "$work/race.pt" --epochs 2 --race --race-epochs 10
"$work/venv/bin/antpoint" model info "$work/race.pt" --json > race_info.json
"$work/venv/bin/antpoint" predict --model "$work/race.pt" rec.h5 --rpm 300 --json > race.json 2> /dev/null
"$work/venv/bin/python" -c "import json; i = json.load(open('race_info.json')); d = json.load(open('race.json')); assert i['race'] is not None, i; p = d['fault']['probabilities']; assert p['inner'] + p['outer'] >= 1e-3, p; print('wheel: predict --json without torch ok (a model with a race network, run on the record), spall probability', round(p['inner'] + p['outer'], 4))"
# With --raw-experts, so that a raw-window expert's numpy path runs without torch too, mixed and
# with its kind given.
quietly python3 -m antpoint train --dataset "$work/tiny.h5" --out "$work/raw.pt" --epochs 2 --experts --raw-experts outer --raw-expert-epochs 2
"$work/venv/bin/antpoint" model info "$work/raw.pt" --json > raw_info.json
"$work/venv/bin/antpoint" predict --model "$work/raw.pt" rec.h5 --rpm 300 --json > raw.json 2> /dev/null
"$work/venv/bin/antpoint" predict --model "$work/raw.pt" rec.h5 --rpm 300 --kind outer --json > raw_given.json 2> /dev/null
"$work/venv/bin/python" -c "import json; i = json.load(open('raw_info.json')); d = json.load(open('raw.json')); g = json.load(open('raw_given.json')); assert i['expert_networks']['outer'] == 'raw_window', i; assert g['fault']['kind_given'] == 'outer', g; print('wheel: predict --json and --kind outer without torch ok (a raw-window outer expert), axis error', d['axis_error_arcsec']['median'], 'and', g['axis_error_arcsec']['median'], 'arcsec')"
