#!/usr/bin/env bash
# The curl walkthrough of api/examples/README.md, against a running sindyrld:
# create a pendulum session, push transitions, refit, read Ξ and the equations, act, predict,
# delete. Needs curl and jq. BASE_URL defaults to http://127.0.0.1:8080.
#
# Each request prints "== METHOD PATH -> STATUS" (the session id shown as {id}) and then its
# answer; the script stops with exit 1 when a status is not the documented one. A test runs it
# against a live daemon and compares these lines and the equations with README.md.
set -euo pipefail

BASE_URL="${BASE_URL:-http://127.0.0.1:8080}"
HERE="$(cd "$(dirname "$0")" && pwd)"
ID=""
BODY=""

# call EXPECTED_STATUS METHOD PATH [curl arguments...]: sets BODY to the answer.
call() {
  local expected=$1 method=$2 path=$3
  shift 3
  local out status shown
  out=$(curl -sS -X "$method" -w '\n%{http_code}' "$@" "$BASE_URL$path")
  status=${out##*$'\n'}
  BODY=${out%$'\n'*}
  BODY=${BODY%$'\n'}
  shown=$path
  [ -n "$ID" ] && shown=${path//$ID/\{id\}}
  echo "== $method $shown -> $status"
  if [ "$status" != "$expected" ]; then
    echo "walkthrough: $method $shown answered $status, documented $expected: $BODY" >&2
    exit 1
  fi
}
json=(-H 'Content-Type: application/json')

# 1. Is the daemon up?
call 200 GET /healthz
echo "$BODY"

# 2. Create a session: the contract's example configuration. The answer is the session
#    object with every default filled in.
call 201 POST /v1/sessions "${json[@]}" --data-binary @"$HERE/pendulum_session.json"
ID=$(jq -r .id <<<"$BODY")
jq -c '{id, name, buffer_size, model_version, model: .model.kind, planner: .planner.kind}' <<<"$BODY"

# 3. No model before the first fit: 409 not_ready.
call 409 GET "/v1/sessions/$ID/model"
echo "$BODY"

# 4. Push 300 transitions of the true pendulum (make_pendulum_transitions.py). refit.every is
#    25 and min_samples 100, so this request also fits the first model.
call 200 POST "/v1/sessions/$ID/transitions" "${json[@]}" \
  --data-binary @"$HERE/pendulum_transitions.json"
echo "$BODY"

# 5. Refit now, on the most recent refit.window (400) transitions.
call 200 POST "/v1/sessions/$ID/refit" "${json[@]}" -d '{}'
jq -c '.model | {version, samples: .fit.samples, nonzero: .fit.nonzero, iterations: .fit.iterations}' <<<"$BODY"

# 6. The model: Ξ (one row per state, one column per feature) and PySINDy's equations.
call 200 GET "/v1/sessions/$ID/model"
jq -c '.features' <<<"$BODY"
jq -c '.coefficients[] | map(. * 1000 | round / 1000)' <<<"$BODY"  # rounded for reading
jq -r '.equations[]' <<<"$BODY"

# 7. The next action for the pendulum hanging at rest (θ = 0), planned with the model.
call 200 POST "/v1/sessions/$ID/act" "${json[@]}" -d '{"x": [1, 0, 0], "t": 0}'
echo "$BODY"

# 8. Roll the model forward under three actions: len(u) + 1 states, the first being x.
call 200 POST "/v1/sessions/$ID/predict" "${json[@]}" \
  -d '{"x": [1, 0, 0], "u": [[4], [4], [4]], "t": 0}'
echo "$BODY"

# 9. A bad request names the offending field.
call 400 POST "/v1/sessions/$ID/act" "${json[@]}" -d '{"x": [1, 0]}'
echo "$BODY"

# 10. Delete the session; it is gone.
call 204 DELETE "/v1/sessions/$ID"
call 404 GET "/v1/sessions/$ID"
echo "$BODY"
