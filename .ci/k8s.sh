#!/usr/bin/env bash
# CI step for deploy/k8s: every manifest against the Kubernetes API schemas
# (kubernetes-validate from PyPI carries them, so no cluster and no network past
# PyPI; --strict refuses unknown fields; the ServiceMonitor, a CRD, is only
# warned about), then deploy/k8s/check.py for what the schemas cannot see (the
# planner's threads from the CPU limit, the disruption budget, scraping, Redis'
# password, names that refer to each other). A few seconds once the venv exists.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

venv="$(mktemp -d "${TMPDIR:-/tmp}/coax-k8s-venv.XXXXXX")"
trap 'rm -rf "$venv"' EXIT
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet "kubernetes-validate==1.37.0" "pyyaml>=6"

"$venv/bin/kubernetes-validate" --strict --quiet -k 1.31.0 deploy/k8s/*.yaml
"$venv/bin/python" deploy/k8s/check.py deploy/k8s
