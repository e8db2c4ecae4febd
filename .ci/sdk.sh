#!/usr/bin/env bash
# SDKs from the committed OpenAPI document, in two languages: a Python client with
# openapi-python-client (fresh venv from PyPI) and TypeScript types with
# openapi-typescript, checked by `tsc --strict` (npm registry). Fails if either
# generator warns or drops a schema, or if the core models and operations are missing
# from the Python client.
#
# Environment:
#   PYTHON   interpreter for the venv (default: python3)
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
doc="$root/openapi/openapi.json"
started=$(date +%s)
work="$(mktemp -d "${TMPDIR:-/tmp}/coax-sdk.XXXXXX")"
trap 'rm -rf "$work"' EXIT

echo "sdk.sh: openapi-python-client"
"${PYTHON:-python3}" -m venv "$work/venv"
"$work/venv/bin/pip" install -q --disable-pip-version-check \
    "openapi-python-client==0.29.1" "ruff==0.17.7"
(cd "$work" && PATH="$work/venv/bin:$PATH" openapi-python-client generate \
    --path "$doc" --output-path "$work/python" > "$work/python.log" 2>&1) || {
    cat "$work/python.log"; echo "sdk.sh: openapi-python-client failed" >&2; exit 1; }
if grep -Eq "Warning|Unable to process|Failure to process" "$work/python.log"; then
    cat "$work/python.log"
    echo "sdk.sh: openapi-python-client warned or dropped a schema" >&2
    exit 1
fi
package="$work/python/coax_client"
for f in models/session_config.py models/human_config.py models/robot_config.py \
    models/session_view.py models/plan_request.py models/observation.py \
    api/sessions/create_session.py api/sessions/observe.py api/sessions/plan.py \
    api/sessions/list_sessions.py api/sessions/events.py; do
    [[ -f "$package/$f" ]] || { echo "sdk.sh: the Python client has no $f" >&2; exit 1; }
done
"$work/venv/bin/pip" install -q --disable-pip-version-check "$work/python"
"$work/venv/bin/python" - <<'PY'
from coax_client.models import SessionConfig, ParameterGrid, ParameterName
from coax_client.api.sessions import create_session
config = SessionConfig(parameters=[ParameterGrid(name=ParameterName.DESIRED_VELOCITY, min_=10.0, max_=36.0, count=27)])
body = config.to_dict()
assert body["parameters"][0]["name"] == "desired_velocity", body
assert callable(create_session.sync)
print("sdk.sh: the generated Python client builds a SessionConfig:", body)
PY

echo "sdk.sh: openapi-typescript"
mkdir -p "$work/ts"
(cd "$work/ts" && npm install --silent --no-audit --no-fund \
    "openapi-typescript@7.13.0" "typescript@5.9.3" > "$work/npm.log" 2>&1) || {
    cat "$work/npm.log"; echo "sdk.sh: npm install failed" >&2; exit 1; }
# A field with a default may be left out of a request (the server fills it in):
# not "non-nullable", which openapi-typescript assumes by default.
"$work/ts/node_modules/.bin/openapi-typescript" "$doc" --default-non-nullable false \
    -o "$work/ts/coax.d.ts"
cat > "$work/ts/use.ts" <<'TS'
import type { components, paths } from "./coax";
const config: components["schemas"]["SessionConfig"] = {
  parameters: [{ name: "desired_velocity", min: 10, max: 36, count: 27 }],
};
type Created = paths["/v1/sessions"]["post"]["responses"][201]["content"]["application/json"];
const id = (v: Created): string => v.id;
export { config, id };
TS
"$work/ts/node_modules/.bin/tsc" --noEmit --strict "$work/ts/use.ts"
echo "sdk.sh: Python and TypeScript SDKs generated cleanly in $(( $(date +%s) - started )) s"
