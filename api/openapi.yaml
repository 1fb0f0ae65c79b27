openapi: 3.0.3
info:
  title: sindyrld
  version: 0.1.0
  description: |
    The sindyrld planning service, API v1: per-session replay buffers and sparse (SINDy)
    dynamics models, fitted with STLSQ (PySINDy's semantics), and the next action planned by
    rolling candidate action sequences through the model (random shooting or CEM).

    Two baselines share the interface: `model.kind: nn`, a feed-forward network dynamics
    model inside the same planner, and `agent.kind: dqn`, a model-free DQN that learns from
    the transitions' costs and chooses actions itself (docs/baselines.md).

    This file is the project's contract. It adds to the API v1 contract it was written
    against (response fields, the history object, transport errors) and renames or drops
    nothing of it.

    General rules:
    - Bodies are JSON. Any Content-Type is accepted when the body parses as JSON (curl -d
      sends application/x-www-form-urlencoded). A body must be sent with a Content-Length: a
      chunked body is refused with 411 `length_required`, one with a Content-Encoding other
      than identity (gzip, br, ...) with 415 `unsupported_media_type`, both before the body is
      read (a compressed or chunked body could otherwise grow past the size limit). A body
      over the daemon's `--max-body-bytes` (default 16 MiB) is 413 `payload_too_large`,
      answered before the body is read; the daemon then reads and drops the rest of that body
      (up to four times `--max-body-bytes`, at least 4 MiB, while bytes keep coming within 1 s
      of each other, within `--read-timeout` in all) and closes the connection, so a client
      that sends the whole body before it reads gets the 413 rather than a reset. A POST
      without Content-Length has an empty body. A NUL byte anywhere in a body (JSON has none,
      not even inside a string, where it is written `\u0000`) is 400 `invalid_json`: nothing
      after it is ignored.
    - Query parameters, one rule on every route: each route takes the ones its operation
      lists below (`start` and `limit` on GET .../transitions, `members` on GET .../model;
      every other route, the dashboard's pages included, takes none). An unknown parameter,
      one given more than once, or a value not of its kind (an integer in its range; true or
      false) is 400 `invalid_argument` naming it (`'x' is not a query parameter of this
      endpoint (it takes none)`, `members is given more than once`), checked before the
      session is looked up and before anything is done.
    - Messages that echo client text (a name, a key, a term, an id, a query parameter) show
      control characters escaped, so a message is always whole: `\u0000` for text from a body
      (`state_names[0] ('c\u0000') must be a name ...`), `%00` for bytes from the target (ids,
      query parameters).
    - Numbers must be finite: NaN, Infinity and literals beyond double range (1e400) are 400
      `invalid_argument` naming the field. Integers must be integral (3.0 is accepted as 3,
      3.7 is refused). Unknown fields are refused with their JSON path
      (`model.optimizer.treshold is not a known field`). A field given as null counts as
      absent (its default applies, or it is reported as required).
    - Every status >= 400 carries `{"error": {"code", "message"}}`; the message is one
      sentence naming the offending field. A failing request changes nothing: a batch of
      transitions is stored whole or not at all.
    - Storage: with `--data-dir`, a request that writes (creating or deleting a session,
      transitions, step, refit) and whose write or fsync fails (a full disk, a disk error) is
      507 `storage_unavailable`, the message saying what failed; nothing of it is stored, in
      memory or on disk, and reads go on. The daemon takes writes again by itself once the
      disk does (docs/operations.md, "A full disk and failing writes").
    - Responses contain only finite numbers; a value that is not finite (a diverged
      rollout, for example) is null.
    - A known path with a method it does not serve is 405 `method_not_allowed` with an Allow
      header; OPTIONS on a known path answers 204 with Allow. HEAD is served wherever GET is.
    - Limits beyond the core's own ranges, so that one request cannot exhaust the daemon: at
      most 64 state and 64 action names, 1000 library features, buffer.capacity 10^7,
      planner.population × planner.horizon 10^7, planner.population × features 2·10^7,
      history_limit 1000, 100000 predict steps, model.ensemble.n_subset 10^7, JSON nesting
      64 levels. Networks (nn, dqn):
      10^6 parameters each; nn parameters × history_limit 2·10^7; max(model.nn.first_steps,
      model.nn.steps) × model.nn.batch_size × parameters 2·10^10 (one fit);
      planner.population × planner.horizon × nn parameters 10^10 (one plan);
      agent.batch_size × parameters 10^8 (one gradient step per transition);
      agent.buffer_capacity × observation size 2·10^7. agent.kind dyna: the policy network
      10^6 parameters; agent.policy.sparse.library 1000 features over the states.
    - Tenants: a daemon started with `--tokens FILE` (lines `TOKEN TENANT`) requires
      `Authorization: Bearer TOKEN` on every request but `GET /healthz` and the dashboard's
      static files (`/ui`, `/ui/sessions/{id}`, `/ui/assets/{name}`), /metrics included;
      without one, or with one that matches no tenant, the answer is 401 `unauthorized` with
      `WWW-Authenticate: Bearer realm="sindyrld"` (plus `error="invalid_token"` when a token
      was sent), before anything else is checked. A session belongs to the tenant that created
      it: to any other tenant it is 404 `not_found` on every route, exactly as an id nobody
      holds, and it is never listed. Without `--tokens` there is one anonymous tenant and no
      authentication (the daemon says so in its start-up log).
    - Operator limits, each a daemon flag with a default (docs/operations.md): sessions in all
      (`--max-sessions`, 10000) and per tenant (`--max-sessions-per-tenant`, 1000);
      buffer.capacity and agent.buffer_capacity (`--max-buffer-capacity`, 10^6);
      planner.population × planner.horizon × planner.iterations (iterations only for cem;
      `--max-plan-budget`, 10^7); the rollout kernel's work of one act (`--max-plan-cost`,
      1.5·10^10): that budget × the copies planner.uncertainty rolls out (an ensemble's particles
      or members) × 4 for rk4 × (features × states, or an nn's parameters, + 50 for the
      step's own work), about 2 s of one act at the default; the design matrix of one fit
      (`--max-fit-cells`, 5·10^7): (buffer.capacity + model.ensemble.n_models × the rows per
      member) × features, about 8 bytes × 3 of memory per cell; history_limit (`--max-history`,
      100); the work of one training of an agent.kind dyna policy (`--max-train-cost`, 10^12,
      in the units of `--max-plan-cost`): agent.policy.steps_per_fit × (the model step as a
      plan counts it + for ppo (1 + 3 × ppo.epochs) × the policy and value networks'
      parameters, for gradient 3 × the policy network's parameters + the model step × (1 +
      states + actions) for its Jacobian). A valid configuration past one is 429 `resource_exhausted`, the message naming the
      field and the flag; the fixed limits above stay 400 `invalid_argument`.
    - Fairness: plans and fits run `--threads` (default 8) at once, at most
      `--max-threads-per-tenant` (default half of them) of one tenant, a freed slot going to
      the tenants with work waiting in turn. A request waiting for its own session (an act
      behind another act of the same session) holds no slot, so one tenant's queue does not
      delay another tenant's requests.
    - Connections: a request (line, headers, body) must arrive whole within `--read-timeout`
      seconds (default 10) of its first byte, else 408 `request_timeout` and the connection
      closes; an idle keep-alive connection closes after `--keep-alive-timeout` seconds
      (default 5), sooner when the daemon is near `--max-connections` (default 256); past that
      many open connections a new one is answered 503 `unavailable` with Retry-After at once.
      A GET, HEAD or OPTIONS request that carries a body is answered and the connection closed.
      At most `--max-connections-per-address` (default 128) are open from one client address;
      past that the new one is answered 503 `unavailable` too.
    - HTTP framing (RFC 9112), checked before anything else is: the methods are GET, HEAD,
      POST, PUT, PATCH, DELETE and OPTIONS (case-sensitive), the versions HTTP/1.0 and
      HTTP/1.1, the target a path (origin-form; bytes outside printable ASCII
      percent-encoded), lines end with CRLF; refused are obsolete line folding, whitespace
      before a colon, a bare CR or LF, control bytes in a field, Content-Length given twice or
      not a number, Content-Length with Transfer-Encoding, and an HTTP/1.1 request without
      exactly one Host. Such a request is answered 400 `bad_request` (414 when the target is
      over 8192 bytes, 431 when the header section is over 16384 bytes or 100 fields) with a
      message saying what was wrong, and the connection is closed; nothing after it on the
      connection is read. Pipelined requests are answered in order. Percent-decoding is per
      path segment (`%2F` stays inside its segment).
servers:
  - url: http://127.0.0.1:8080
# Enforced only when the daemon runs with --tokens (see Tenants above).
security:
  - bearer: []
paths:
  /healthz:
    get:
      operationId: health
      summary: Liveness
      security: []
      responses:
        "400": {$ref: "#/components/responses/BadRequest"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The daemon is serving.
          content:
            application/json:
              schema:
                type: object
                required: [status]
                properties:
                  status: {type: string, enum: [ok]}
  /metrics:
    get:
      operationId: metrics
      summary: Counters and gauges in the Prometheus text format (version 0.0.4)
      description: |
        Needs a bearer token like any other route when the daemon has --tokens (Prometheus:
        `authorization: {credentials_file: ...}` in the scrape config); the figures are the
        daemon's totals and name no tenant or session. Families: sindyrld_build_info,
        sindyrld_start_time_seconds, sindyrld_requests_total{route,method,status} (route is
        the pattern, e.g. /v1/sessions/{id}/act, or "unmatched"),
        sindyrld_request_duration_seconds{route} (histogram), sindyrld_auth_failures_total{reason},
        sindyrld_sessions, sindyrld_transitions_stored, sindyrld_transitions_accepted_total,
        sindyrld_refits_total, sindyrld_fit_seconds_total, sindyrld_connections_open,
        sindyrld_connections_accepted_total, sindyrld_connections_refused_total,
        sindyrld_connections_refused_per_address_total and
        sindyrld_connections_closed_total{reason} (docs/operations.md says what each counts).
      responses:
        "400": {$ref: "#/components/responses/BadRequest"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The exposition.
          content:
            text/plain:
              schema: {type: string}
              example: |
                # HELP sindyrld_refits_total Model fits: automatic ones triggered by new transitions and POST .../refit.
                # TYPE sindyrld_refits_total counter
                sindyrld_refits_total 12
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/version:
    get:
      operationId: version
      summary: Name and version of the daemon and of the API
      responses:
        "400": {$ref: "#/components/responses/BadRequest"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: Version.
          content:
            application/json:
              schema:
                type: object
                required: [name, version, api]
                properties:
                  name: {type: string, enum: [sindyrld]}
                  version: {type: string, example: 0.1.0}
                  api: {type: string, enum: [v1]}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/sessions:
    post:
      operationId: createSession
      summary: Create a session
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/SessionConfig"}
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "201":
          description: The session object, every default filled in.
          headers:
            Location:
              description: /v1/sessions/{id}
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Session"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "429": {$ref: "#/components/responses/ResourceExhausted"}
        "507": {$ref: "#/components/responses/StorageUnavailable"}
    get:
      operationId: listSessions
      summary: All sessions, in creation order
      responses:
        "400": {$ref: "#/components/responses/BadRequest"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: Session summaries.
          content:
            application/json:
              schema:
                type: object
                required: [sessions]
                properties:
                  sessions:
                    type: array
                    items: {$ref: "#/components/schemas/SessionSummary"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/sessions/{id}:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    get:
      operationId: getSession
      summary: The session object
      responses:
        "400": {$ref: "#/components/responses/BadRequest"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: Its full configuration with defaults filled in, and its state.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Session"}
        "404": {$ref: "#/components/responses/NotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
    delete:
      operationId: deleteSession
      summary: Delete a session (requests already running on it finish)
      responses:
        "400": {$ref: "#/components/responses/BadRequest"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "204": {description: Deleted.}
        "404": {$ref: "#/components/responses/NotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "507": {$ref: "#/components/responses/StorageUnavailable"}
  /v1/sessions/{id}/transitions:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    get:
      operationId: getTransitions
      summary: Read the stored transitions back, oldest first
      description: |
        The replay buffer's transitions from position `start` (0: the oldest still held; the
        buffer keeps the most recent buffer.capacity), at most `limit` of them, each with the
        t it was stored with. `start` at or past buffer_size gives an empty list. Page with
        start += the number returned; total_pushed − buffer_size transitions were evicted.
        Unknown, repeated or malformed query parameters: 400 invalid_argument naming them.
      parameters:
        - name: start
          in: query
          required: false
          schema: {type: integer, minimum: 0, maximum: 10000000, default: 0}
        - name: limit
          in: query
          required: false
          schema: {type: integer, minimum: 1, maximum: 10000, default: 1000}
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: A page of stored transitions.
          content:
            application/json:
              schema:
                type: object
                required: [transitions, start, buffer_size, total_pushed]
                properties:
                  transitions:
                    type: array
                    items: {$ref: "#/components/schemas/Transition"}
                  start: {type: integer}
                  buffer_size: {type: integer, description: Transitions held now.}
                  total_pushed: {type: integer, description: Transitions ever stored.}
              example:
                transitions:
                  - {x: [0.1, 0.2], u: [0.3], x_next: [0.12, 0.23], t: 0.0}
                start: 0
                buffer_size: 1
                total_pushed: 1
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
    post:
      operationId: addTransitions
      summary: Store transitions; may trigger an automatic refit
      description: |
        The batch is validated whole first and stored whole or not at all. When refit.every
        > 0, at least `every` transitions arrived since the last fit and min_samples are
        stored, the session refits on the most recent refit.window transitions before
        answering (`refit: true`).

        Episodes: a transition whose `t` is below the previous transition's (earlier in the
        batch, or the last one stored) starts a new episode, as `sindyrl run --episodes N`
        sends them (t from 0 in each episode, one session). It is accepted and stored as
        given, in push order: the buffer and its window hold transitions, not trajectories,
        and each fit row comes from one transition alone (x, u, x_next; the derivative target
        uses the session's dt, never a difference of t), so no row spans the boundary and the
        fit is the same as without it. A transition without `t` gets the previous
        transition's t + dt, so it continues the episode it follows. The event stream
        reports these transitions like any others (no event of their own). Equal times are
        allowed too.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [transitions]
              additionalProperties: false
              properties:
                transitions:
                  type: array
                  minItems: 1
                  items: {$ref: "#/components/schemas/Transition"}
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: Stored.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/PushResult"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "411": {$ref: "#/components/responses/LengthRequired"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "507": {$ref: "#/components/responses/StorageUnavailable"}
  /v1/sessions/{id}/refit:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    post:
      operationId: refit
      summary: Fit the model now
      description: |
        sindy, ls: STLSQ or ridge on the window. nn: `first_steps` Adam steps from seeded
        weights on the first fit, then `steps` more from the current weights (docs/baselines.md).
        A dqn session has no dynamics model: 400 invalid_argument naming agent.kind.
        model.form mass_matrix: 409 not_ready also when the det-M guard refuses the fit (the
        message gives det M's range); the previous model stays.
      requestBody:
        description: "`{}` or an empty body: the configured refit.window."
        required: false
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                window:
                  type: integer
                  minimum: 0
                  maximum: 10000000
                  description: Fit on the most recent this many transitions; 0 the whole buffer.
                ensemble:
                  type: object
                  additionalProperties: false
                  description: |
                    Explicit ensemble draws, to reproduce another tool's ensemble exactly (a
                    session with model.ensemble only). Either list may be omitted (then drawn
                    from model.ensemble.seed); each list's length must equal n_models.
                  properties:
                    rows:
                      type: array
                      description: |
                        Per member, row indices into the fit window (oldest = 0), repeats
                        allowed. At most n_models lists, each at most max(buffer.capacity,
                        model.ensemble.n_subset) long (else 400 naming the list); (buffer.capacity
                        + the listed rows) × features at most `--max-fit-cells` (else 429),
                        checked before the fit.
                      items: {type: array, minItems: 1, items: {type: integer, minimum: 0}}
                    features:
                      type: array
                      description: Per member, the library feature indices it keeps.
                      items: {type: array, items: {type: integer, minimum: 0}}
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The new current model.
          content:
            application/json:
              schema:
                type: object
                required: [model]
                properties:
                  model: {$ref: "#/components/schemas/Model"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "429": {$ref: "#/components/responses/ResourceExhausted"}
        "409":
          description: not_ready, the window holds fewer transitions than the library has features (nn; fewer than 2).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "507": {$ref: "#/components/responses/StorageUnavailable"}
  /v1/sessions/{id}/model:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    get:
      operationId: getModel
      summary: The current model
      description: |
        sindy, ls: Ξ, feature names, equations, fit statistics. nn: no Ξ (features,
        coefficients and equations are null and `note` says why), the network's architecture
        and the fit's training loss and sample count. A dqn session answers 200 from the start
        with its Q-network and training state (DqnReport): it has no fitted model.
      parameters:
        - name: members
          in: query
          required: false
          schema: {type: string, enum: ["true", "false"], default: "false"}
          description: "true adds `members`, every ensemble member's coefficients (a session with model.ensemble)."
      responses:
        "400": {$ref: "#/components/responses/BadRequest"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The current model, or a dqn session's agent.
          content:
            application/json:
              schema:
                oneOf:
                  - {$ref: "#/components/schemas/Model"}
                  - {$ref: "#/components/schemas/DqnReport"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/NotReady"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/sessions/{id}/model/code:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    get:
      operationId: getModelCode
      summary: The current model as code (C99, NumPy or LaTeX)
      description: |
        sindy and ls models (an ensemble: its served, aggregate coefficients), only the
        nonzero terms, every library term kind (monomials, powers, sin/cos, products) with its
        exact derivative. The leading comment gives the model version, the kind, whether the
        model is continuous (f = dx/dt) or discrete (f is the next state x[k+1]), and the
        state and action order. `c`: `void f(const double* x, const double* u, double t,
        double* xdot)` and `void jacobian(const double* x, const double* u, double t, double*
        dfdx, double* dfdu)`, dfdx row-major nx × nx (dfdx[i*nx + j] = ∂f_i/∂x_j), dfdu
        row-major nx × nu; needs only `<math.h>`. `python`: NumPy, `f(x, u, t=0.0)` with x of
        shape (n, nx) and u (n, nu) → (n, nx), `jacobian(x, u, t=0.0)` → (dfdx (n, nx, nx),
        dfdu (n, nx, nu)); 1-D inputs are one row. `latex`: an `aligned` block, one equation
        per state with the session's names, coefficients to 6 significant digits. A model
        of form mass_matrix has the same functions and layouts: f forms M(q) and r from
        their nonzero terms and solves M·ẇ = r at each point (a partial-pivot LU written
        into the C, np.linalg.solve over the rows in NumPy), the coordinates' rows being the
        exact kinematics; jacobian is exact, ∂ẇ = M⁻¹·(∂r − ∂M·ẇ) plus the kinematics' own
        derivatives; latex writes each velocity row implicitly, ẇᵢ + Σ a·φ·ẇⱼ = rᵢ. An nn
        model is refused (400 naming lang: it has no equations and evaluates in float32, so
        no export would reproduce it; use predict), as is a dqn session (no model).
      parameters:
        - name: lang
          in: query
          required: true
          schema: {type: string, enum: [c, python, latex]}
          description: The language; missing, repeated or another value is 400 naming lang.
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The code.
          content:
            text/plain:
              schema: {type: string}
        "400":
          description: lang missing, repeated or unknown; another query parameter; an nn model or a dqn session (the message names lang and says why).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/NotReady"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/sessions/{id}/model/history:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    get:
      operationId: getModelHistory
      summary: The last history_limit fitted models, oldest first
      description: The last entry is the current model; empty before the first fit, and always for a dqn session.
      responses:
        "400": {$ref: "#/components/responses/BadRequest"}
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The history.
          content:
            application/json:
              schema:
                type: object
                required: [models, limit]
                properties:
                  models:
                    type: array
                    items: {$ref: "#/components/schemas/Model"}
                  limit:
                    type: integer
                    description: The session's history_limit.
        "404": {$ref: "#/components/responses/NotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/sessions/{id}/policy:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    get:
      operationId: getPolicy
      summary: An agent.kind dyna session's newest trained policy
      description: |
        The policy trained in the session's models (one training after each published model,
        warm-started from the previous policy), the history of its trainings, and the sparse
        policy distilled from it (null when the distillation failed). With a `--data-dir`
        the policy is stored with the session and served as it was after a restart. 409
        `not_ready` before the first trained policy (with agent.policy.train background, also
        while the first training runs after the first fit); 400 for a session of another
        agent.kind, which trains no policy.
      parameters:
        - name: weights
          in: query
          required: false
          schema: {type: string, enum: ["true", "false"], default: "false"}
          description: "true adds `weights`: the networks' layers, log-std and observation filter."
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The policy.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/PolicyReport"}
        "400":
          description: invalid_argument, a session whose agent.kind is not dyna, or a query parameter that is unknown or not true/false.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409":
          description: not_ready, no policy has been trained yet.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
              example: {error: {code: not_ready, message: "this session has no trained policy yet; a policy is trained after each fitted model (push transitions and refit first; with agent.policy.train background, ask again once it is trained)"}}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/sessions/{id}/act:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    post:
      operationId: act
      summary: The next action for a state
      description: |
        Before the first fit (or with `explore: true`) the action is drawn uniformly within
        the bounds from the session's seeded exploration stream (`source: exploration`,
        expected_cost null). After it, the planner rolls candidate sequences through the
        current model from x at time t (`source: planner`). The same seed and the same
        requests give the same actions.

        agent.kind dqn: the ε-greedy action on the agent's grid (`source: exploration` or
        `policy`; model_version 0, expected_cost null, no plan). `greedy: true` gives the
        greedy action without a random draw. ε decays per observed transition, not per act.
        `explore` is refused (400) for dqn.

        agent.kind dyna: before the first trained policy the planner acts as above. After it,
        with agent.policy.act `policy`, the policy's mean action (the network's, or the sparse
        policy's with serve `sparse`), clipped to the bounds: `source: policy`, the
        `policy_version` that acted, the model_version it was last trained in, expected_cost
        null. With act `guided` the planner plans, starting from the policy's rollout, with
        ppo's value network as the terminal cost (`source: planner`). `explore: true` gives an exploration action as for mbrl.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/ActRequest"}
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The action.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/ActResult"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/sessions/{id}/predict:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    post:
      operationId: predict
      summary: Roll the current model forward under given actions
      description: |
        Euler steps x + dt·f(x, u) of the current model (sparse or nn), angle pairs put back
        on the unit circle after every step: the planner's rollout. Each action is first
        clipped to the session's action_bounds, as `act`'s answers and the environments'
        actions are (u = [[9]] with bounds [-4, 4] predicts what [[4]] does). A dqn session
        has no model: 400 invalid_argument naming agent.kind.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [x, u]
              additionalProperties: false
              properties:
                x: {$ref: "#/components/schemas/State"}
                u:
                  type: array
                  minItems: 1
                  maxItems: 100000
                  items: {$ref: "#/components/schemas/Action"}
                  description: The actions, one per step; each is clipped to action_bounds.
                t: {type: number, default: 0, description: Time of x.}
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: len(u) + 1 states, the first being x.
          content:
            application/json:
              schema:
                type: object
                required: [states]
                properties:
                  states:
                    type: array
                    items:
                      type: array
                      items: {type: number, nullable: true}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/NotReady"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/sessions/{id}/linearize:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    post:
      operationId: linearize
      summary: The current model's exact derivatives at a point, and the planner step's
      description: |
        Matrices are arrays of rows; a Jacobian's row is the output, its column the input (the
        state_names order, then action_names). A = ∂f/∂x and B = ∂f/∂u of the model itself
        (continuous: ẋ = f(x, u); discrete: the map x_{k+1} = f(x_k, u_k)); A_d = ∂F/∂x and
        B_d = ∂F/∂u of one planner step x_{k+1} = F(x_k, u_k) exactly as rollouts take it:
        the session's planner.integrator (euler or rk4; a discrete model's map) and dt, u held
        over the step, then every angle pair put back on the unit circle, differentiated by the
        chain rule through the stages and the projection (which maps each pair's radial
        direction to 0). All are exact, not differenced: sparse models through the library's
        term derivatives and Ξ, nn models by backpropagation through the network. u is used
        as given (not clipped to action_bounds). An ensemble's A, B, A_d, B_d are those of
        its aggregate model (the served Ξ). A dqn session has no model: 400 invalid_argument
        naming agent.kind.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/LinearizeRequest"}
            example: {x: [-1, 0, 0], u: [0], t: 0}
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The linearization.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Linearization"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/NotReady"}
        "422": {$ref: "#/components/responses/NoSolution"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/sessions/{id}/lqr:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    post:
      operationId: lqr
      summary: The infinite-horizon discrete LQR of the planner step's linearization at a point
      description: |
        The discrete LQR of (A_d, B_d), the step's linearization at (x, u, t) as `linearize`
        gives it (an ensemble's aggregate): P is the stabilizing solution of the discrete
        algebraic Riccati equation P = Q + A_dᵀPA_d − A_dᵀPB_d·(R + B_dᵀPB_d)⁻¹·B_dᵀPA_d and
        K = (R + B_dᵀPB_d)⁻¹·B_dᵀPA_d; the control law is u_k = u − K·(x_k − x). Q and R
        default to the Gauss–Newton Hessian of the session's stage cost at (x, u, t) (Σ 2w·∇r·∇rᵀ
        over the terms; R is 2·Σ of each action's action-term weights, so it must have one with
        a positive weight per action, else 400 naming the cost). Solved by the structured
        doubling algorithm; no stabilizing solution (P growing without bound, a doubling that
        does not converge, a Riccati residual over 1e-8 of ‖P‖, or a closed loop A_d − B_d·K
        with spectral radius ≥ 1) is 422 no_solution with the reason. A dqn session has no
        model: 400 invalid_argument naming agent.kind.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/LqrRequest"}
            example: {x: [-1, 0, 0], u: [0]}
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The gain and the Riccati solution.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/LqrResult"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/NotReady"}
        "422": {$ref: "#/components/responses/NoSolution"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/sessions/{id}/step:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    post:
      operationId: step
      summary: Store one transition and get the next action, in one round trip
      description: |
        Exactly what `transitions` with that one transition followed by `act` at x_next and
        time t would answer; an automatic refit, when due, happens before the action is
        planned. `t` (the time of x_next) defaults to transition.t + dt, so it is required
        when the transition has no `t`: without both, the answer is 400 invalid_argument
        ("t is required when transition.t is not given") and nothing is stored. The whole
        body is validated first: if anything is invalid nothing is stored and no action is
        returned.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [transition]
              additionalProperties: false
              properties:
                transition: {$ref: "#/components/schemas/Transition"}
                t:
                  type: number
                  description: |
                    Time of x_next, for the action. Default transition.t + dt; required when
                    transition.t is not given.
                return_plan: {type: boolean, default: false}
                explore: {type: boolean, default: false}
                greedy:
                  type: boolean
                  default: false
                  description: agent.kind dqn, the greedy action; accepted and ignored by the model-based agent.
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The push result and the action.
          content:
            application/json:
              schema:
                allOf:
                  - {$ref: "#/components/schemas/PushResult"}
                  - {$ref: "#/components/schemas/ActResult"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "507": {$ref: "#/components/responses/StorageUnavailable"}
  /v1/sessions/{id}/events:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
      - name: Last-Event-ID
        in: header
        required: false
        description: |
          The id of the last event a reader saw (TOTAL:VERSION, or TOTAL:VERSION:POLICY once a
          dyna session has a trained policy, as the events' `id` fields):
          the stream then starts with what changed since, and sends nothing until something
          does when nothing has. Without it the stream starts with the current state. Anything
          else is 400 `invalid_argument`.
        schema: {type: string, pattern: "^[0-9]{1,18}:[0-9]{1,18}(:[0-9]{1,18})?$", example: "1200:14"}
    get:
      operationId: sessionEvents
      summary: The session's changes as server-sent events
      description: |
        A `text/event-stream` (WHATWG HTML, server-sent events), chunked, that stays open:

            retry: 3000

            id: 1200:13
            event: transitions
            data: {"buffer_size": 1200, "total_pushed": 1200, "model_version": 14}

            id: 1200:14
            event: refit
            data: {"model_version": 14, "refit_at": "2024-05-01T12:34:56.789Z",
                   "at_transition": 1200, "samples": 400, "rmse": [0.01, 0.2], "nonzero": 5,
                   "iterations": 3, "seconds": 0.0001}

            id: 1200:14:3
            event: policy
            data: {"policy_version": 3, "model_version": 14, "trainer": "gradient",
                   "surrogate_return": -41.2, "policy_return": -40.8, "seconds": 2.1,
                   "sparse_nonzero": 4, "sparse_return": -43.0}

            : keep-alive

            event: end
            data: {"reason": "deleted"}

        (each data field is one line; wrapped here). `transitions`: transitions were stored;
        the session's counts and its current model version. `refit`: a model was published
        (a refit, automatic or asked for); `model_version` and the model's `fit` fields, as in
        GET .../model, and `refit_at`. `policy` (agent.kind dyna): a policy was trained in
        the model `model_version`; the trainer's surrogate return of its last iteration, the
        network's and the sparse policy's returns on the same starts (null where not finite,
        and the sparse ones when its distillation failed), its nonzero terms, the training's
        seconds; GET .../policy has the rest. An event's id is the state the reader is at
        after it (transitions ever stored : model version it has been told of, and : policy
        version once there is a policy), so a reader that
        reconnects with Last-Event-ID gets exactly what it missed, also from a daemon
        restarted on its --data-dir.

        Coalesced: the stream sends the latest state, never a queue. Changes while it writes
        or within 0.1 s of its last frame are sent as one transitions event (the latest
        counts), at most one refit event (the latest model: GET .../model/history has any
        between) and at most one policy event (the latest policy; its training history has
        any between). The first frames are the current state (a transitions event, a refit
        event once there is a model, a policy event once there is a policy), or, with
        Last-Event-ID, only what changed since.

        A comment (`: keep-alive`) is sent after `--event-keep-alive` seconds (default 5)
        without a frame. The stream ends with an `end` event when the session is deleted,
        and without one when the daemon stops (within about 0.1 s) or the client goes.
        Each open stream holds a connection (and its thread) of the daemon: at most
        `--max-event-streams` (default 64) in all and `--max-event-streams-per-tenant`
        (default 16) per tenant; past either, 429 `resource_exhausted` naming the flag. The
        same tenant rules as every session route: a token when tokens are on, another
        tenant's session is 404. No query parameters (one is 400).
      responses:
        "414": {$ref: "#/components/responses/UriTooLong"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "200":
          description: The stream (Cache-Control no-store, X-Accel-Buffering no).
          content:
            text/event-stream:
              schema: {type: string}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "429": {$ref: "#/components/responses/ResourceExhausted"}
  /ui:
    get:
      operationId: dashboard
      summary: The dashboard page (the session list)
      description: |
        A static page built into the daemon; its script reads the API with the token the user
        gives it (kept in the tab's sessionStorage, sent as a bearer header) and follows a
        session through its events stream. Served without a token (it holds nothing of a
        tenant's), as are /ui/sessions/{id} and /ui/assets/{name}, each with
        `Content-Security-Policy: default-src 'none'; script-src 'self'; style-src 'self';
        img-src 'self'; connect-src 'self'; base-uri 'none'; form-action 'none';
        frame-ancestors 'none'`, `X-Content-Type-Options: nosniff`,
        `Referrer-Policy: no-referrer`, `X-Frame-Options: DENY`, `Cache-Control: no-store`.
      security: []
      responses:
        "400": {$ref: "#/components/responses/BadRequest"}
        "200":
          description: index.html
          content:
            text/html: {schema: {type: string}}
  /ui/sessions/{id}:
    parameters:
      - {$ref: "#/components/parameters/SessionId"}
    get:
      operationId: dashboardSession
      summary: The dashboard page of one session (the same page; its script reads the path)
      description: |
        Always 200: whether the session exists (for the token's tenant) is for the API to say,
        and the page shows its answer.
      security: []
      responses:
        "400": {$ref: "#/components/responses/BadRequest"}
        "200":
          description: index.html
          content:
            text/html: {schema: {type: string}}
  /ui/assets/{name}:
    parameters:
      - name: name
        in: path
        required: true
        description: a file of the page (app.mjs, app.css, uPlot.iife.min.js, ...)
        schema: {type: string}
    get:
      operationId: dashboardAsset
      summary: A script, style sheet or image of the page
      security: []
      responses:
        "400": {$ref: "#/components/responses/BadRequest"}
        "200":
          description: The file, with its content type.
        "404": {$ref: "#/components/responses/NotFound"}
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: A token of the daemon's --tokens file; it names the tenant.
  parameters:
    SessionId:
      name: id
      in: path
      required: true
      description: |
        The session id: 16 lowercase hex digits (random), after `NAME-` when the daemon runs
        with `--node-id NAME` (letters and digits, at most 32).
      schema: {type: string, pattern: "^([A-Za-z0-9]{1,32}-)?[0-9a-f]{16}$"}
  responses:
    BadRequest:
      description: invalid_json (the body is not JSON, holds a NUL byte, is empty where an object is needed, or nests deeper than 64 levels), invalid_argument (a field is missing, of the wrong type or shape, out of range, unknown, or not finite; a query parameter is unknown, repeated or malformed) or bad_request (the HTTP framing is invalid; the connection is closed).
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          examples:
            shape:
              value: {error: {code: invalid_argument, message: "transitions[3].x has 2 values; this session's state has 3"}}
            unknown:
              value: {error: {code: invalid_argument, message: model.optimizer.treshold is not a known field}}
            json:
              value: {error: {code: invalid_json, message: "the body is not valid JSON: parse error at line 1, column 2: ..."}}
            framing:
              value: {error: {code: bad_request, message: "the request has two Content-Length fields"}}
    NotFound:
      description: not_found, no such session (or route).
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    NotReady:
      description: not_ready, the session has no fitted model yet.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    NoSolution:
      description: no_solution, the request is well formed but the problem it asks has no solution at this point (lqr without a stabilizing solution; a model whose derivatives overflow at x and u); the message gives the reason.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: no_solution, message: "no stabilizing LQR solution at this point: the closed loop A_d − B_d·K has spectral radius 1.1 ≥ 1: the linearization has an unstable mode that the actions cannot stabilize"}}
    UriTooLong:
      description: bad_request, the request target is over 8192 bytes; the connection is closed.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: bad_request, message: "the request target is longer than 8192 bytes"}}
    HeaderFieldsTooLarge:
      description: bad_request, the header section is over 16384 bytes or 100 fields; the connection is closed.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: bad_request, message: "the request has more than 100 header fields"}}
    LengthRequired:
      description: length_required, a chunked (Transfer-Encoding) request body.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    PayloadTooLarge:
      description: payload_too_large, the body is over --max-body-bytes (answered before the body is read; the daemon drains up to four times the limit before it closes, so the answer is not reset away).
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    UnsupportedMediaType:
      description: unsupported_media_type, a Content-Encoding request body or multipart/form-data.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Unauthorized:
      description: unauthorized, the daemon has --tokens and the request carries no bearer token or one that matches no tenant.
      headers:
        WWW-Authenticate:
          description: Bearer realm="sindyrld" (with error="invalid_token" when a token was sent).
          schema: {type: string}
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          example: {error: {code: unauthorized, message: "this daemon requires a bearer token: send Authorization: Bearer TOKEN"}}
    StorageUnavailable:
      description: storage_unavailable, with --data-dir the write or fsync this request needed failed (a full disk, a disk error); nothing of the request was stored, in memory or on disk. Reads go on; writes succeed again once the disk takes them, without a restart.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          examples:
            full:
              value: {error: {code: storage_unavailable, message: "the data directory is full (No space left on device): session 1f89fe954c5d0f66's log could not be written; nothing of this request was stored"}}
            create:
              value: {error: {code: storage_unavailable, message: "the data directory is full (No space left on device): the new session's files could not be written; no session was created"}}
    ResourceExhausted:
      description: resource_exhausted, a configured limit would be passed (sessions in all or per tenant, buffer capacity, planning budget, plan cost, fit cells, history length); the message names the field and the daemon flag.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
          examples:
            sessions:
              value: {error: {code: resource_exhausted, message: "this tenant holds 1000 sessions, its limit (--max-sessions-per-tenant); delete one first"}}
            buffer:
              value: {error: {code: resource_exhausted, message: "buffer.capacity is 5000000; this daemon allows at most 1000000 (--max-buffer-capacity)"}}
            budget:
              value: {error: {code: resource_exhausted, message: "planner.population × planner.horizon × planner.iterations is 20000000; this daemon allows at most 10000000 (--max-plan-budget)"}}
            plan_cost:
              value: {error: {code: resource_exhausted, message: "planner.population × planner.horizon × (the library's 990 features × 42 states + 50) is 416300000000; this daemon allows at most 15000000000 per act (--max-plan-cost)"}}
            fit_cells:
              value: {error: {code: resource_exhausted, message: "(buffer.capacity + model.ensemble.n_models × the rows of each (1000000, model.ensemble.n_subset)) × the library's 15 features is 76500000 design-matrix values for one fit; this daemon allows at most 50000000 (--max-fit-cells)"}}
  schemas:
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message]
          properties:
            code:
              type: string
              enum: [invalid_json, invalid_argument, bad_request, unauthorized, not_found,
                     method_not_allowed, request_timeout, not_ready, length_required,
                     payload_too_large, unsupported_media_type, no_solution, resource_exhausted,
                     storage_unavailable, internal, unavailable]
              description: |
                invalid_json 400, invalid_argument 400, bad_request 400 (414 for a long
                target, 431 for a large header section: the HTTP framing is invalid and the
                connection is closed), unauthorized 401, not_found 404,
                method_not_allowed 405, request_timeout 408, not_ready 409, length_required 411,
                payload_too_large 413, unsupported_media_type 415, no_solution 422 (well
                formed, but the problem it asks has no solution at this point: an LQR without
                a stabilizing solution), resource_exhausted 429,
                storage_unavailable 507 (with --data-dir: this request's write or fsync
                failed, nothing of it was stored), internal 500 (a bug: the daemon logs it, keeps serving, and the message says
                nothing more), unavailable 503 (too many open connections: retry).
            message:
              type: string
              description: One sentence naming the offending field.
    Name:
      type: string
      pattern: "^[A-Za-z_][A-Za-z0-9_]*$"
      maxLength: 64
      description: A state or action component name; unique across states and actions.
    State:
      type: array
      items: {type: number}
      description: One finite number per state name.
    Action:
      type: array
      items: {type: number}
      description: One finite number per action name.
    Transition:
      type: object
      required: [x, u, x_next]
      additionalProperties: false
      properties:
        x: {$ref: "#/components/schemas/State"}
        u: {$ref: "#/components/schemas/Action"}
        x_next: {$ref: "#/components/schemas/State"}
        t:
          type: number
          description: |
            Time of x. Default the previous transition's t + dt (0 for the first). Below the
            previous transition's t: a new episode, stored as given (POST .../transitions).
    AnglePair:
      type: object
      required: [cos, sin]
      additionalProperties: false
      properties:
        cos: {$ref: "#/components/schemas/Name"}
        sin: {$ref: "#/components/schemas/Name"}
      description: Two different state names that embed one angle as (cos, sin).
    Library:
      type: object
      additionalProperties: false
      description: |
        All monomials of the state and action variables up to polynomial_degree (PySINDy's
        PolynomialLibrary order and names), then the explicit terms. Without either,
        polynomial_degree 2. At most 1000 features.
      properties:
        polynomial_degree:
          type: integer
          minimum: 0
          maximum: 6
          nullable: true
          description: Null (in responses) when the library has explicit terms only.
        include_bias: {type: boolean, default: true}
        terms:
          type: array
          default: []
          items: {type: string}
          description: |
            Explicit terms: `1`, or factors joined by `*`, a factor being a name with an
            optional integer power (`thdot^2`, 1 to 10) or `sin(name)` / `cos(name)`.
            Duplicates (also of polynomial terms) are refused.
          example: ["sin_th*thdot", "cos(thdot)"]
        angle_identities:
          type: string
          enum: [reduce, keep]
          description: |
            Default reduce when `angles` is not empty, keep otherwise. With reduce, for each
            declared pair (c, s), a monomial m·s^k with k ≥ 2 is left out when m·s^(k−2) and
            m·c²·s^(k−2) are both in the library (c² + s² = 1 makes the three collinear, so
            their coefficients would be arbitrary). keep leaves the library as it is.
        dropped:
          type: array
          readOnly: true
          items: {type: string}
          description: "In the session object: the features that reduce left out (empty for keep). Ignored in a request."
          example: ["sin_th^2"]
    Ensemble:
      type: object
      additionalProperties: false
      description: |
        E-SINDy with PySINDy's EnsembleOptimizer semantics (model.kind sindy and ls): each
        member is fit with the session's optimizer on bagged rows and/or a library with
        features dropped at random; the served coefficients are the element-wise aggregate.
      properties:
        n_models: {type: integer, minimum: 1, maximum: 1000, default: 20}
        bagging: {type: boolean, default: true, description: Draw rows per member.}
        replace: {type: boolean, default: true, description: Draw rows with replacement.}
        n_subset:
          type: integer
          minimum: 1
          nullable: true
          default: null
          maximum: 10000000
          description: |
            Rows per member; null: all n with replacement, ⌊0.6·n⌋ without. (buffer.capacity +
            n_models × the rows per member, counted at a full buffer) × features is at most
            `--max-fit-cells` (429 past it).
        library_ensemble: {type: boolean, default: false, description: Drop features per member.}
        n_candidates_to_drop: {type: integer, minimum: 1, maximum: 1000, default: 1}
        aggregate: {type: string, enum: [median, mean], default: median}
        seed: {type: integer, minimum: 0, maximum: 18446744073709551615, default: 0, description: The members' draws.}
    SindyOptimizer:
      type: object
      additionalProperties: false
      description: STLSQ with PySINDy's semantics (model.kind sindy).
      properties:
        threshold: {type: number, minimum: 0, default: 0.1}
        alpha: {type: number, minimum: 0, default: 0.05, description: Ridge penalty, not scaled by n.}
        max_iter: {type: integer, minimum: 1, maximum: 1000, default: 20}
        normalize_columns: {type: boolean, default: false}
        unbias: {type: boolean, default: true}
    LsOptimizer:
      type: object
      additionalProperties: false
      description: Ridge least squares on the whole library (model.kind ls).
      properties:
        alpha: {type: number, minimum: 0, default: 0.0001}
    NnOptions:
      type: object
      additionalProperties: false
      description: |
        model.kind nn: a feed-forward network (ReLU hidden layers, linear output) from (x, u)
        to ẋ, trained with Adam on the refit window, inputs and targets standardised by the
        window's statistics. Each is checked (`model.nn.lr must be a number in (0, 1]`).
      properties:
        hidden:
          type: array
          minItems: 1
          maxItems: 8
          items: {type: integer, minimum: 1, maximum: 1024}
          default: [64, 64]
          description: Hidden layer sizes.
        lr: {type: number, exclusiveMinimum: true, minimum: 0, maximum: 1, default: 0.001, description: Adam learning rate.}
        batch_size: {type: integer, minimum: 1, maximum: 65536, default: 64, description: Minibatch, drawn from the refit window (a smaller window is used whole).}
        steps: {type: integer, minimum: 0, maximum: 1000000, default: 200, description: Gradient steps of each later fit, continuing from the current weights and Adam state.}
        first_steps: {type: integer, minimum: 1, maximum: 1000000, default: 1000, description: Gradient steps of the first fit, from seeded weights.}
        init: {type: string, enum: [he_uniform, he_normal, xavier_uniform, lecun_uniform], default: he_uniform}
        seed: {type: integer, minimum: 0, maximum: 18446744073709551615, default: 1, description: Initial weights and minibatch order.}
    ModelOptions:
      type: object
      additionalProperties: false
      description: |
        sindy and ls take library and optimizer; nn takes nn and refuses library and
        optimizer (400, `model.library does not apply to model.kind nn ...`); nn is refused
        for sindy and ls. The session object echoes the fields of its kind only. With
        `form: mass_matrix` (sindy, ls) the model takes mechanics instead of library, and
        refuses library, ensemble.library_ensemble and the discrete derivative target.
      properties:
        kind:
          type: string
          enum: [sindy, ls, nn]
          default: sindy
        form:
          type: string
          enum: [explicit, mass_matrix]
          default: explicit
          description: |
            explicit: ẋ = Θ(x, u)·Ξᵀ. mass_matrix (sindy, ls): M(q)·ẇ = r(q, w, u) over
            `mechanics`, the kinematic rows exact (a linear coordinate's derivative is its
            velocity, an angle pair's (−sin·w, cos·w)). M's entries are sums of the trig basis
            φ(q) (products of degree ≤ 2 of the angles' cos and sin, sin² left out, linear
            coordinates not entering), M_ii fixed to 1; r's library is φ(q) × {1, each action,
            each velocity, each product of two velocities}. Each velocity row is fitted by the
            session's optimizer. A fit whose smallest det M over the angle torus (16 points
            per angle) is below 1e-3 of its largest is refused: refit answers 409 not_ready
            with the reason, an automatic refit keeps the previous model and logs it.
            Rollouts solve M·ẇ = r; derivatives are ∂ẇ = M⁻¹·(∂r − ∂M·ẇ).
        mechanics:
          type: object
          additionalProperties: false
          required: [coordinates, velocities]
          description: |
            model.form mass_matrix only (required there). Every state must be a coordinate
            (or part of one) or a velocity, each used once; velocities[i] is the time
            derivative of coordinates[i]. At most 4 angle coordinates.
          properties:
            coordinates:
              type: array
              minItems: 1
              items:
                oneOf:
                  - {type: string, description: A state name (a linear coordinate).}
                  - type: object
                    additionalProperties: false
                    required: [cos, sin]
                    description: A pair declared in the session's angles.
                    properties:
                      cos: {type: string}
                      sin: {type: string}
              example: ["x", {"cos": "cos_th", "sin": "sin_th"}]
            velocities:
              type: array
              items: {type: string}
              example: ["x_dot", "thdot"]
        derivative:
          type: string
          enum: [forward, midpoint, discrete]
          default: forward
          description: |
            forward: target (x_next − x)/dt, library at (x, u). midpoint: the same target,
            library at ((x + x_next)/2, u), a declared angle pair's midpoint taken on the
            circle (the average (c, s) over its norm); removes the forward difference's
            O(dt) bias. discrete: target x_next, library at (x, u); the model is a map,
            rollouts iterate it and its equations are PySINDy's discrete print lines. sindy
            and ls only.
        library: {$ref: "#/components/schemas/Library"}
        optimizer:
          description: The fields of the chosen kind only.
          oneOf:
            - {$ref: "#/components/schemas/SindyOptimizer"}
            - {$ref: "#/components/schemas/LsOptimizer"}
        nn: {$ref: "#/components/schemas/NnOptions"}
        ensemble: {$ref: "#/components/schemas/Ensemble"}
    AgentOptions:
      type: object
      additionalProperties: false
      description: |
        Who chooses the actions. `mbrl` (the default): the planner with the learned model;
        it takes no other field. `dqn`: the model-free DQN baseline (docs/baselines.md),
        exactly one action, actions on a uniform grid of `actions` values from low to high.
        Its reward is −ℓ(x_next, u, t + dt) of the session's cost; every observed transition
        is stored and followed by one minibatch gradient step once the replay buffer holds a
        minibatch. A dqn session does not use model, refit or planner: they are still checked
        and echoed as given (so the session object round-trips), and refit / predict are
        refused. The session object echoes every dqn field with its default. `dyna`: the
        model-based agent's model (model, refit, planner exactly as for mbrl) plus a policy
        trained in each published model, its options under `policy` (the only other field
        it takes; the session object echoes them all with their defaults).
      properties:
        kind: {type: string, enum: [mbrl, dqn, dyna], default: mbrl}
        policy: {$ref: "#/components/schemas/DynaPolicyOptions"}
        hidden:
          type: array
          minItems: 1
          maxItems: 8
          items: {type: integer, minimum: 1, maximum: 1024}
          default: [64, 64]
          description: Q-network hidden layer sizes (ReLU; linear output, one value per action).
        actions: {type: integer, minimum: 2, maximum: 1001, default: 11, description: Discrete actions, ends included.}
        epsilon_start: {type: number, minimum: 0, maximum: 1, default: 1.0}
        epsilon_decay: {type: number, exclusiveMinimum: true, minimum: 0, maximum: 1, default: 0.995, description: "ε ← max(epsilon_min, ε·epsilon_decay) after each observed transition."}
        epsilon_min: {type: number, minimum: 0, default: 0.05, description: At most epsilon_start.}
        buffer_capacity: {type: integer, minimum: 1, maximum: 1000000, default: 2000, description: Replay ring.}
        gamma: {type: number, minimum: 0, exclusiveMaximum: true, maximum: 1, default: 0.95}
        lr: {type: number, exclusiveMinimum: true, minimum: 0, maximum: 1, default: 0.001, description: Adam learning rate.}
        batch_size: {type: integer, minimum: 1, maximum: 4096, default: 32, description: "Minibatch, uniform with replacement; at most buffer_capacity."}
        target_sync: {type: integer, minimum: 1, maximum: 1000000, default: 100, description: Gradient steps between copies into the target network.}
        loss: {type: string, enum: [huber, squared], default: huber, description: "On the TD error; huber with δ = 1."}
        observation:
          type: string
          enum: [state, state+reference]
          default: state
          description: "state+reference appends r(t) and dr/dt of each sine-reference cost term (refused when the cost has none)."
        init: {type: string, enum: [he_uniform, he_normal, xavier_uniform, lecun_uniform], default: he_uniform}
        seed: {type: integer, minimum: 0, maximum: 18446744073709551615, default: 1, description: Initial weights, exploration and minibatch draws (three streams).}
    DynaPolicyOptions:
      type: object
      additionalProperties: false
      description: |
        agent.kind dyna: after each published model the policy is trained further (warm start)
        for steps_per_fit surrogate steps: rollouts of rollout.length steps in the model, from
        states of the buffer (`buffer`) or of its first 200 transitions (`initial`), the reward
        being −ℓ of the session's cost, an episode ending early where the model's state is not
        finite. The rollouts step the model as the planner does (planner.integrator, angle
        pairs back on the unit circle).
      properties:
        trainer:
          type: string
          enum: [ppo, gradient]
          default: ppo
          description: "ppo: clipped PPO with GAE, a Gaussian policy and a value network (sindy-rl's defaults). gradient: the policy's gradient through the model's derivatives over gradient.horizon steps, discounted."
        hidden:
          type: array
          maxItems: 8
          items: {type: integer, minimum: 1, maximum: 1024}
          default: [64, 64]
          description: The policy network's hidden layer sizes (PPO's value network has [64, 64]).
        activation: {type: string, enum: [tanh, relu], default: tanh}
        seed: {type: integer, minimum: 0, maximum: 18446744073709551615, default: 0, description: The networks' initial weights and the training's draws.}
        train:
          type: string
          enum: [background, sync]
          default: background
          description: "background: act serves the newest trained policy while the next trains on a thread of its own (a model published meanwhile waits; an older waiting one is dropped). sync: the request that published the model (refit, or the transitions/step that refit) returns when the training is done; reproducible, for experiments."
        steps_per_fit: {type: integer, minimum: 1, maximum: 100000000, default: 200000, description: "Surrogate (model) steps per training, in whole trainer iterations (at least one). Bounded by --max-train-cost."}
        rollout:
          type: object
          additionalProperties: false
          properties:
            length: {type: integer, minimum: 1, default: 200, description: Steps of an episode in the model.}
            start: {type: string, enum: [buffer, initial], default: buffer}
        ppo:
          type: object
          additionalProperties: false
          properties:
            learning_rate: {type: number, default: 0.0003}
            gamma: {type: number, default: 0.99}
            lambda: {type: number, default: 0.95}
            clip: {type: number, default: 0.2, description: The policy ratio's clip ε.}
            batch: {type: integer, default: 4000, description: Surrogate steps per iteration.}
            minibatch: {type: integer, default: 128}
            epochs: {type: integer, default: 30}
            value_clip: {type: number, default: 0.2}
            grad_clip: {type: number, default: 0.5, description: The global gradient norm's cap.}
            value_coef: {type: number, default: 0.5}
            entropy_coef: {type: number, default: 0.0}
        gradient:
          type: object
          additionalProperties: false
          properties:
            horizon: {type: integer, default: 50}
            batch: {type: integer, default: 64, description: Rollouts per update.}
            learning_rate: {type: number, default: 0.001}
            gamma: {type: number, default: 0.99}
        act:
          type: string
          enum: [policy, guided]
          default: policy
          description: "After the first trained policy: policy serves its mean action (source policy); guided runs the session's planner seeded with the policy's rollout and, where the trainer has a value network (ppo), the value as the terminal cost (ilqr: its gradient starts the backward pass, the Hessian taken as 0) (source planner). Before it the planner acts."
        serve:
          type: string
          enum: [nn, sparse]
          default: nn
          description: "The network, or the sparse policy distilled from it (the network while a distillation is missing)."
        terminal:
          type: string
          enum: [value, none]
          default: value
          description: "An extension of the contract: act guided's terminal cost, the value network's (value: the contract's behaviour, where the trainer has one) or none (the planner seeded with the policy's rollout alone). docs/experiments.md has what the value does on Pendulum-v1."
        sparse:
          type: object
          additionalProperties: false
          description: "The sparse policy (sindy-rl): after each training, the policy's actions on states from surrogate rollouts fitted by STLSQ on this library of the states, the threshold chosen by the fit's held-out error."
          properties:
            library:
              allOf:
                - {$ref: "#/components/schemas/Library"}
              description: "As model.library, over the state names only (no actions, no dropped). Default {polynomial_degree: 3}; given without a degree or terms, degree 3."
      example:
        trainer: ppo
        hidden: [64, 64]
        train: background
        steps_per_fit: 200000
        rollout: {length: 200, start: buffer}
        act: policy
        serve: nn
        terminal: value
        sparse: {library: {polynomial_degree: 3}}
    PolicyLayers:
      type: array
      description: "Layer by layer, the input's first: a_l = act(a_{l−1}·w + b) (tanh or relu; the last layer linear)."
      items:
        type: object
        required: [w, b]
        properties:
          w:
            type: array
            description: inputs × outputs, as rows of the inputs.
            items: {type: array, items: {type: number}}
          b: {type: array, items: {type: number}}
    PolicyReport:
      type: object
      required: [policy_version, model_version, trainer, architecture, training, sparse]
      properties:
        policy_version: {type: integer, minimum: 1, description: "1 for the first trained policy, one more per training."}
        model_version: {type: integer, description: The model it was last trained in.}
        trainer: {type: string, enum: [ppo, gradient]}
        architecture:
          type: object
          required: [hidden, activation, inputs, outputs]
          properties:
            hidden: {type: array, items: {type: integer}}
            activation: {type: string, enum: [tanh, relu]}
            inputs: {type: integer, description: The states.}
            outputs: {type: integer, description: The actions.}
        training:
          type: object
          required: [iterations, surrogate_steps, surrogate_return, seconds, history]
          description: Totals over every training of this policy; surrogate_return is the last training's.
          properties:
            iterations: {type: integer, description: Optimizer updates (gradient) or PPO iterations.}
            surrogate_steps: {type: integer, description: Model steps taken (a batched step of n rows counts n).}
            surrogate_return:
              type: number
              nullable: true
              description: The trainer's mean return of its last iteration; null when not finite (a rollout diverged).
            seconds: {type: number}
            history:
              type: array
              description: Each training, oldest first (at most 1000).
              items:
                type: object
                required: [policy_version, model_version, surrogate_return, seconds]
                properties:
                  policy_version: {type: integer}
                  model_version: {type: integer}
                  surrogate_return: {type: number, nullable: true}
                  seconds: {type: number}
        sparse:
          type: object
          nullable: true
          description: The distilled sparse policy; null when the last distillation failed.
          required: [feature_names, coefficients, equations, nonzero, surrogate_return]
          properties:
            feature_names: {type: array, items: {type: string}}
            coefficients:
              type: array
              description: One row per action, one number per feature.
              items: {type: array, items: {type: number}}
            equations:
              type: array
              items: {type: string}
              example: ["u = -10.200 sin_th +  3.100 thdot"]
            nonzero: {type: integer, description: Nonzero coefficients over all actions.}
            surrogate_return: {type: number, nullable: true, description: "The sparse policy's mean return in the model, on the starts the network is measured on; null when not finite."}
            network_return: {type: number, nullable: true, description: "An extension of the contract: the network's mean-action return in the model on the same starts; null when not finite."}
            error: {type: number, nullable: true, description: "An extension of the contract: the distillation's held-out RMS error against the network's actions, in action units."}
        weights:
          type: object
          description: "With ?weights=true. The action is the mean centre + half_range ⊙ y(z), y the network's output at z = (x − obs_mean) / obs_std, clipped to the bounds; its std half_range ⊙ exp(log_std)."
          required: [layers, log_std, obs_mean, obs_std, centre, half_range]
          properties:
            layers: {$ref: "#/components/schemas/PolicyLayers"}
            log_std: {type: array, items: {type: number}}
            obs_mean: {type: array, items: {type: number}}
            obs_std: {type: array, items: {type: number}}
            centre: {type: array, items: {type: number}, description: The action bounds' centres.}
            half_range: {type: array, items: {type: number}, description: The action bounds' half-ranges (1 where a bound is not finite).}
            value:
              type: object
              description: "ppo: the value network (reads z as the policy does; one output)."
              properties:
                layers: {$ref: "#/components/schemas/PolicyLayers"}
      example:
        policy_version: 3
        model_version: 3
        trainer: ppo
        architecture: {hidden: [64, 64], activation: tanh, inputs: 3, outputs: 1}
        training: {iterations: 150, surrogate_steps: 600000, surrogate_return: -412.5, seconds: 41.2,
                   history: [{policy_version: 1, model_version: 1, surrogate_return: -610.0, seconds: 13.9}]}
        sparse: {feature_names: ["1", "cos_th", "sin_th", "thdot"], coefficients: [[0.0, 0.0, -2.1, -0.8]],
                 equations: ["u = -2.100 sin_th + -0.800 thdot"], nonzero: 2, surrogate_return: -450.2}
    PlannerOptions:
      type: object
      additionalProperties: false
      description: |
        random_shooting: `population` sequences of i.i.d. uniform actions within bounds over
        `horizon` steps; the first action of the cheapest is returned. cem adds iterations,
        elites, alpha, init_std, min_std (refused for random_shooting) and warm-starts from
        the previous plan. ilqr: iterative LQR with box-constrained actions from the previous
        plan shifted one step (the first: `ilqr.init`), options under `ilqr` (cem's fields are
        refused for it); only uncertainty.mode aggregate (any other mode is refused naming
        planner.uncertainty.mode). act with return_plan adds its states and gains.
      properties:
        kind: {type: string, enum: [random_shooting, cem, ilqr], default: random_shooting}
        horizon: {type: integer, minimum: 1, maximum: 1000, default: 30}
        population: {type: integer, minimum: 1, maximum: 1000000, default: 500}
        seed: {type: integer, minimum: 0, maximum: 18446744073709551615, default: 1}
        iterations: {type: integer, minimum: 1, maximum: 100, default: 5}
        elites: {type: integer, minimum: 0, default: 0, description: "0: max(2, population / 10); at most population."}
        alpha: {type: number, minimum: 0, exclusiveMaximum: true, maximum: 1, default: 0.1, description: "Smoothing: new = alpha·old + (1 − alpha)·elite statistic."}
        init_std: {type: number, exclusiveMinimum: true, minimum: 0, default: 0.5, description: Initial std as a fraction of (high − low).}
        min_std: {type: number, minimum: 0, default: 0, description: Floor on the std, in action units.}
        integrator:
          type: string
          enum: [euler, rk4]
          default: euler
          description: How rollouts step a continuous model; ignored for model.derivative discrete.
        ilqr:
          type: object
          additionalProperties: false
          description: |
            planner.kind ilqr only. Per act, `iterations` iterations of: the exact linearization
            of the step and the stage cost along the nominal, a backward pass (each step's
            feedforward from a box QP over the action bounds, feedback on its free actions,
            Q_uu + μI), and a line search over `line_search_steps` step sizes log-spaced from 1
            down to min_step, keeping the cheapest if it is cheaper than the nominal. μ starts
            at regularization.initial, is multiplied by factor when a backward pass fails or no
            step size is cheaper and divided by it after a cheaper one, within [min, max].
          properties:
            iterations: {type: integer, minimum: 1, maximum: 100, default: 2}
            line_search_steps: {type: integer, minimum: 1, maximum: 100, default: 10}
            min_step: {type: number, exclusiveMinimum: true, minimum: 0, maximum: 1, default: 0.001}
            regularization:
              type: object
              additionalProperties: false
              description: "0 < min ≤ initial ≤ max, factor > 1, all finite."
              properties:
                initial: {type: number, default: 1.0}
                factor: {type: number, exclusiveMinimum: true, minimum: 1, default: 2.0}
                min: {type: number, exclusiveMinimum: true, minimum: 0, default: 1.0e-6}
                max: {type: number, default: 1.0e+6}
            init:
              type: string
              enum: [zero, sampling]
              default: zero
              description: "The first plan of a session: zero actions clipped into the bounds, or random shooting's best of `population` sequences. Every later plan starts from the previous one."
            warm_start:
              type: string
              enum: [actions, policy]
              default: actions
              description: "An extension of the contract: how a later plan starts from the previous one. actions: its actions shifted one step, the last repeated (open loop). policy: its local policy u = ū + K·(x − x̄) shifted one step and rolled from the new state (closed loop), what an unstable system such as the cart-double-pendulum needs."
        uncertainty:
          type: object
          additionalProperties: false
          description: |
            How the planner uses an ensemble. aggregate: plan with the served coefficients.
            tsinf: each candidate is rolled out as `particles` particles, particle j with
            member j mod n_models for the whole horizon; cost = the particles' mean. ts1: as
            tsinf, but every particle draws a member at each step. mean_std: every member
            rolls out each candidate; cost = mean + kappa·std over members. Without
            model.ensemble only aggregate is valid.
          properties:
            mode: {type: string, enum: [aggregate, tsinf, ts1, mean_std], default: aggregate}
            particles: {type: integer, minimum: 1, maximum: 1000, default: 20}
            kappa: {type: number, minimum: 0, default: 1.0}
            divergence:
              type: string
              enum: [any, drop]
              default: any
              description: "A particle whose rollout leaves the finite numbers: any makes the candidate's cost +∞; drop scores the finite ones (+∞ only if none is)."
    CostTerm:
      description: |
        Exactly one of state, angle, action. ℓ(x, u, t) is the sum of the terms:
        state: weight·(x − target)²; state with reference: weight·(x − r(t))²,
        r(t) = offset + amplitude·sin(2π·t/period + phase); angle:
        weight·wrap(atan2(sin, cos) − target)², wrap to (−π, π]; action: weight·u².
      oneOf:
        - type: object
          required: [state]
          additionalProperties: false
          properties:
            state: {$ref: "#/components/schemas/Name"}
            target: {type: number, default: 0}
            reference:
              type: object
              required: [sine]
              additionalProperties: false
              properties:
                sine:
                  type: object
                  additionalProperties: false
                  properties:
                    amplitude: {type: number, default: 1}
                    period: {type: number, exclusiveMinimum: true, minimum: 0, default: 1}
                    phase: {type: number, default: 0}
                    offset: {type: number, default: 0}
            weight: {type: number, minimum: 0, default: 1}
        - type: object
          required: [angle]
          additionalProperties: false
          properties:
            angle: {$ref: "#/components/schemas/AnglePair"}
            target: {type: number, default: 0}
            weight: {type: number, minimum: 0, default: 1}
        - type: object
          required: [action]
          additionalProperties: false
          properties:
            action: {$ref: "#/components/schemas/Name"}
            weight: {type: number, minimum: 0, default: 1}
    SessionConfig:
      type: object
      required: [state_names, action_names, dt, action_bounds, cost]
      additionalProperties: false
      properties:
        name: {type: string, maxLength: 256, default: ""}
        state_names:
          type: array
          minItems: 1
          maxItems: 64
          items: {$ref: "#/components/schemas/Name"}
        action_names:
          type: array
          minItems: 1
          maxItems: 64
          items: {$ref: "#/components/schemas/Name"}
        dt: {type: number, exclusiveMinimum: true, minimum: 0, description: Control step in seconds.}
        action_bounds:
          type: object
          required: [low, high]
          additionalProperties: false
          description: One value per action; low < high element by element.
          properties:
            low: {$ref: "#/components/schemas/Action"}
            high: {$ref: "#/components/schemas/Action"}
        angles:
          type: array
          default: []
          items: {$ref: "#/components/schemas/AnglePair"}
          description: |
            Rollouts put each pair back on the unit circle after every step. A state belongs
            to at most one pair.
        model: {$ref: "#/components/schemas/ModelOptions"}
        buffer:
          type: object
          additionalProperties: false
          properties:
            capacity: {type: integer, minimum: 1, maximum: 10000000, default: 100000}
        refit:
          type: object
          additionalProperties: false
          properties:
            every: {type: integer, minimum: 0, default: 25, description: "Refit automatically after this many new transitions; 0: only on POST .../refit."}
            window: {type: integer, minimum: 0, maximum: 10000000, default: 400, description: "Fit on the most recent this many transitions; 0: the whole buffer."}
            min_samples: {type: integer, minimum: 0, maximum: 10000000, default: 100, description: No automatic refit below this buffer size.}
            half_life:
              type: number
              exclusiveMinimum: true
              minimum: 0
              description: "Forgetting (transitions; absent: none): rows of the window are weighted 2^(−age/half_life), age 0 for the newest, in every least-squares step."
        planner: {$ref: "#/components/schemas/PlannerOptions"}
        cost:
          type: object
          required: [terms]
          additionalProperties: false
          properties:
            terms:
              type: array
              minItems: 1
              maxItems: 256
              items: {$ref: "#/components/schemas/CostTerm"}
        agent: {$ref: "#/components/schemas/AgentOptions"}
        history_limit: {type: integer, minimum: 1, maximum: 1000, default: 50, description: Models kept in the model history.}
      example:
        name: pendulum-online
        state_names: [cos_th, sin_th, thdot]
        action_names: [u]
        dt: 0.05
        action_bounds: {low: [-4], high: [4]}
        angles: [{cos: cos_th, sin: sin_th}]
        model:
          kind: sindy
          library: {polynomial_degree: 2}
          optimizer: {threshold: 0.05, alpha: 0.0001, max_iter: 20, normalize_columns: false, unbias: true}
        buffer: {capacity: 100000}
        refit: {every: 25, window: 400, min_samples: 100}
        planner: {kind: random_shooting, horizon: 30, population: 500, seed: 1}
        cost:
          terms:
            - {angle: {cos: cos_th, sin: sin_th}, target: 3.141592653589793, weight: 1.0}
            - {state: thdot, target: 0.0, weight: 0.1}
            - {action: u, weight: 0.001}
    Session:
      description: |
        The configuration with every default filled in (posting it back without the four
        state fields creates an identical session), plus the session's state.
      allOf:
        - {$ref: "#/components/schemas/SessionConfig"}
        - type: object
          required: [id, buffer_size, model_version, created_at, name, angles, model, buffer,
                     refit, planner, agent, history_limit]
          properties:
            id: {type: string, pattern: "^([A-Za-z0-9]{1,32}-)?[0-9a-f]{16}$"}
            buffer_size: {type: integer, description: Transitions stored.}
            model_version: {type: integer, description: 0 before the first fit.}
            created_at: {type: string, format: date-time, example: "2024-05-01T12:34:56.789Z", description: ISO 8601 UTC.}
    SessionSummary:
      type: object
      required: [id, name, kind, agent, buffer_size, model_version, created_at]
      properties:
        id: {type: string}
        name: {type: string}
        kind: {type: string, enum: [sindy, ls, nn], description: "model.kind (not used by a dqn agent)"}
        agent: {type: string, enum: [mbrl, dqn, dyna], description: agent.kind}
        buffer_size: {type: integer}
        model_version: {type: integer}
        created_at: {type: string, format: date-time}
        last_refit_at:
          type: string
          format: date-time
          nullable: true
          description: |
            When this daemon process last published a model of the session (a refit,
            automatic or asked for); null before the first, and after a restart until the next
            (a stored model's time is not kept).
        act_latency:
          type: object
          description: |
            The time act and step took to choose an action (planning, or the DQN's policy),
            in seconds, as the daemon measured it (not the HTTP round trip). Null values
            while count is 0.
          required: [count, last, recent_mean, recent_max]
          properties:
            count: {type: integer, description: actions timed since the daemon started}
            last: {type: number, nullable: true}
            recent_mean: {type: number, nullable: true, description: mean of the latest 64}
            recent_max: {type: number, nullable: true, description: largest of the latest 64}
    Model:
      type: object
      description: |
        One fitted model. sindy, ls: Ξ, features, equations. nn: a network has no Ξ, so
        features, coefficients and equations are null, `note` says so and `network`
        describes it; fit carries the training (steps, loss) instead of nonzero and iterations.
      required: [version, kind, state_names, action_names, features, coefficients, equations, fit]
      properties:
        version: {type: integer, minimum: 1}
        kind: {type: string, enum: [sindy, ls, nn]}
        state_names: {type: array, items: {type: string}}
        action_names: {type: array, items: {type: string}}
        features:
          type: array
          nullable: true
          items: {type: string}
          description: PySINDy-style names ("1", "cos_th", "cos_th sin_th", "thdot^2", ...); null for nn.
          example: ["1", "cos_th", "sin_th", "thdot", "u", "cos_th^2", "cos_th sin_th"]
        coefficients:
          type: array
          nullable: true
          description: Ξ; coefficients[i][j] multiplies features[j] in the derivative of state i (PySINDy's coefficients() layout). null for nn.
          items:
            type: array
            items: {type: number, nullable: true}
        equations:
          type: array
          nullable: true
          items: {type: string}
          description: PySINDy's print() line per state at precision 3, character for character; null for nn.
          example: ["(thdot)' = -9.751 sin_th + -0.103 thdot +  0.994 u"]
        form:
          type: string
          enum: [mass_matrix]
          description: "model.form mass_matrix only (absent for the explicit form). features and coefficients are then r's library and Ξ of the right-hand side (kinematic rows included, exact), and equations[i] reads `(x_dot)' + 0.125 cos_th (thdot)' = 0.995 u + -0.103 x_dot + 0.122 sin_th thdot^2` (terms with rint(c·10³) = 0 left out, \"%.3f name\" joined by \" + \", \"0.000\" for an empty side)."
        mass_matrix:
          type: array
          description: "model.form mass_matrix only: one entry per velocity, in mechanics order; terms[0] is the fixed (w_i)' with coefficient 1, then ẇ_j·φ_k for j ≠ i."
          items:
            type: object
            required: [state, terms, coefficients]
            properties:
              state: {type: string, example: x_dot}
              terms: {type: array, items: {type: string}, example: ["(x_dot)'", "(thdot)'", "cos_th (thdot)'"]}
              coefficients: {type: array, items: {type: number}}
        note:
          type: string
          description: "nn only: why features, coefficients and equations are null."
        network:
          type: object
          description: nn only.
          required: [architecture, layers, parameters, init]
          properties:
            architecture: {type: string, example: "3-64-64-2 relu, linear output"}
            layers: {type: array, items: {type: integer}, description: "Input (states + actions), hidden..., output (states)."}
            parameters: {type: integer, description: Weights and biases.}
            init: {type: string}
        fit:
          type: object
          required: [samples, at_transition, rmse, seconds]
          description: "sindy, ls: also nonzero, iterations. nn: also steps, total_steps, fit_index, initial_loss, loss."
          properties:
            samples: {type: integer, description: Transitions in the fit window.}
            at_transition: {type: integer, description: Transitions ever pushed when the window was taken.}
            rmse:
              type: array
              items: {type: number, nullable: true}
              description: "Per state, of the model against the fit's targets: the forward differences (x_next − x)/dt, or x_next for model.derivative discrete."
        ensemble:
          type: object
          description: "A session with model.ensemble only; the same layout as coefficients. model.form mass_matrix adds mass_matrix_std and mass_matrix_inclusion_probability (one row per velocity, the layout of mass_matrix[i].coefficients), and with ?members=true mass_matrix_members beside members."
          required: [n_models, aggregate, coefficients_std, inclusion_probability]
          properties:
            n_models: {type: integer}
            aggregate: {type: string, enum: [median, mean]}
            coefficients_std:
              type: array
              items: {type: array, items: {type: number}}
              description: The members' standard deviation, element by element.
            inclusion_probability:
              type: array
              items: {type: array, items: {type: number, minimum: 0, maximum: 1}}
              description: The fraction of members whose coefficient is nonzero.
        members:
          type: array
          description: "?members=true only: every member's coefficients."
          items:
            type: array
            items: {type: array, items: {type: number}}
            nonzero: {type: integer, description: sindy, ls.}
            seconds: {type: number, description: Wall time of the fit.}
            iterations: {type: integer, description: "STLSQ thresholding passes (0 for ls); sindy, ls."}
            steps: {type: integer, description: "nn: gradient steps of this fit (first_steps, then steps)."}
            total_steps: {type: integer, description: "nn: gradient steps since the session was created."}
            fit_index: {type: integer, description: "nn: 1 for the first fit."}
            initial_loss: {type: number, nullable: true, description: "nn: mean squared error in standardised units on the window before this fit's steps."}
            loss: {type: number, nullable: true, description: "nn: the same after them (the training loss)."}
      example:
        version: 3
        kind: nn
        state_names: [p, v]
        action_names: [u]
        features: null
        coefficients: null
        equations: null
        note: "model.kind nn is a neural network: it has no feature library, coefficients (Ξ) or equations; network and fit describe it"
        network: {architecture: "3-64-64-2 relu, linear output", layers: [3, 64, 64, 2], parameters: 4546, init: he_uniform}
        fit: {at_transition: 30, samples: 30, rmse: [0.004, 0.05], seconds: 0.03, steps: 200, total_steps: 1400, fit_index: 3, initial_loss: 0.02, loss: 0.001}
    DqnReport:
      type: object
      description: |
        GET .../model of an agent.kind dqn session: no dynamics model (features,
        coefficients and equations null, with a note), and the agent's Q-network and
        training state. Available from creation on.
      required: [kind, state_names, action_names, features, coefficients, equations, note, agent]
      properties:
        kind: {type: string, enum: [dqn]}
        state_names: {type: array, items: {type: string}}
        action_names: {type: array, items: {type: string}}
        features: {type: array, nullable: true, items: {type: string}, description: Always null.}
        coefficients: {type: array, nullable: true, items: {type: array, items: {type: number}}, description: Always null.}
        equations: {type: array, nullable: true, items: {type: string}, description: Always null.}
        note: {type: string}
        agent:
          type: object
          required: [kind, architecture, layers, parameters, observation, action_grid, epsilon,
                     transitions, buffer_size, gradient_steps, target_syncs, loss_function, loss]
          properties:
            kind: {type: string, enum: [dqn]}
            architecture: {type: string, example: "4-64-64-11 relu, linear output"}
            layers: {type: array, items: {type: integer}, description: "Observation size, hidden..., actions."}
            parameters: {type: integer}
            observation: {type: string, enum: [state, state+reference]}
            action_grid: {type: array, items: {type: number}, description: The discrete actions, low to high.}
            epsilon: {type: number, description: The current ε.}
            transitions: {type: integer, description: Transitions observed in total.}
            buffer_size: {type: integer, description: Transitions in the replay ring.}
            gradient_steps: {type: integer}
            target_syncs: {type: integer}
            loss_function: {type: string, enum: [huber, squared]}
            loss: {type: number, nullable: true, description: "Moving average (weight 0.01) of the minibatch TD loss; null before the first gradient step."}
      example:
        kind: dqn
        state_names: [p, v]
        action_names: [u]
        features: null
        coefficients: null
        equations: null
        note: "agent.kind dqn learns no dynamics model: it has no Ξ, refit and predict are refused, and agent describes its Q-network"
        agent: {kind: dqn, architecture: "4-64-64-11 relu, linear output", layers: [4, 64, 64, 11], parameters: 5195, observation: state+reference, action_grid: [-4, -3.2, -2.4, -1.6, -0.8, 0, 0.8, 1.6, 2.4, 3.2, 4], epsilon: 0.05, transitions: 1000, buffer_size: 1000, gradient_steps: 969, target_syncs: 9, loss_function: huber, loss: 0.02}
    Matrix:
      type: array
      description: Rows of numbers; a Jacobian's row is the output, its column the input.
      items:
        type: array
        items: {type: number}
    LinearizeRequest:
      type: object
      required: [x, u]
      additionalProperties: false
      properties:
        x: {$ref: "#/components/schemas/State"}
        u: {$ref: "#/components/schemas/Action"}
        t: {type: number, default: 0, description: Time of x (the step's stages are at t, t + dt/2, t + dt).}
        members:
          type: boolean
          default: false
          description: Add each ensemble member's linearization; refused (400) for a model without model.ensemble.
    LinearizationMatrices:
      type: object
      required: [A, B, A_d, B_d]
      properties:
        A: {$ref: "#/components/schemas/Matrix", description: "∂f/∂x, state_dim × state_dim."}
        B: {$ref: "#/components/schemas/Matrix", description: "∂f/∂u, state_dim × action_dim."}
        A_d: {$ref: "#/components/schemas/Matrix", description: "∂F/∂x of one planner step, state_dim × state_dim."}
        B_d: {$ref: "#/components/schemas/Matrix", description: "∂F/∂u of one planner step, state_dim × action_dim."}
    Linearization:
      allOf:
        - {$ref: "#/components/schemas/LinearizationMatrices"}
        - type: object
          required: [model_version]
          properties:
            model_version: {type: integer, description: The model differentiated.}
            members:
              type: array
              description: With members true, one per ensemble member, in order.
              items: {$ref: "#/components/schemas/LinearizationMatrices"}
      example: {model_version: 7, A: [[0, 0, 0], [0, 0, -1], [0, -9.81, -0.1]], B: [[0], [0], [1]], A_d: [[0, 0, 0], [0, 1, -0.05], [0, -0.4905, 0.995]], B_d: [[0], [0], [0.05]]}
    LqrRequest:
      type: object
      required: [x, u]
      additionalProperties: false
      properties:
        x: {$ref: "#/components/schemas/State"}
        u: {$ref: "#/components/schemas/Action"}
        t: {type: number, default: 0, description: Time of x.}
        Q:
          allOf: [{$ref: "#/components/schemas/Matrix"}]
          description: state_dim × state_dim, symmetric (within 1e-10 of its largest entry) and positive semidefinite. Default the stage cost's Gauss–Newton Hessian in x at (x, u, t).
        R:
          allOf: [{$ref: "#/components/schemas/Matrix"}]
          description: action_dim × action_dim, symmetric and positive definite. Default the stage cost's Gauss–Newton Hessian in u (2·weight of each action term).
    LqrResult:
      type: object
      required: [model_version, K, P, Q, R, closed_loop_eigenvalues, spectral_radius]
      properties:
        model_version: {type: integer}
        K: {$ref: "#/components/schemas/Matrix", description: "action_dim × state_dim: u_k = u − K·(x_k − x)."}
        P: {$ref: "#/components/schemas/Matrix", description: "The Riccati equation's stabilizing solution, state_dim × state_dim."}
        Q: {$ref: "#/components/schemas/Matrix", description: The state weight used (given or the default).}
        R: {$ref: "#/components/schemas/Matrix", description: The action weight used (given or the default).}
        closed_loop_eigenvalues:
          type: array
          description: Eigenvalues of A_d − B_d·K as [re, im], by decreasing modulus (ties by larger real, then imaginary part).
          items:
            type: array
            minItems: 2
            maxItems: 2
            items: {type: number}
        spectral_radius: {type: number, description: The largest modulus of the closed loop's eigenvalues (< 1).}
    PushResult:
      type: object
      required: [accepted, buffer_size, model_version, refit]
      properties:
        accepted: {type: integer}
        buffer_size: {type: integer}
        model_version: {type: integer}
        refit: {type: boolean, description: Whether this request triggered a fit.}
      example: {accepted: 1, buffer_size: 101, model_version: 4, refit: true}
    ActRequest:
      type: object
      required: [x]
      additionalProperties: false
      properties:
        x: {$ref: "#/components/schemas/State"}
        t: {type: number, default: 0, description: Time of x (time-varying cost terms use it).}
        return_plan: {type: boolean, default: false}
        explore: {type: boolean, default: false, description: "An exploration action even after a fit; refused for agent.kind dqn (it explores ε-greedily)."}
        greedy: {type: boolean, default: false, description: "agent.kind dqn: the greedy (evaluation) action, no exploration; accepted and ignored by the model-based agent."}
    ActResult:
      type: object
      required: [u, source, model_version, expected_cost]
      properties:
        u: {$ref: "#/components/schemas/Action"}
        source: {type: string, enum: [planner, exploration, policy], description: "policy: a dqn agent's greedy choice, or a dyna session's trained policy."}
        model_version: {type: integer, description: The model the action was planned with (0 before a fit); for a dyna policy's action, the model it was last trained in.}
        policy_version: {type: integer, minimum: 1, description: "agent.kind dyna, source policy only: the trained policy that acted (GET .../policy)."}
        expected_cost:
          type: number
          nullable: true
          description: The plan's predicted cost; null for exploration or when every rollout diverged.
        plan:
          type: array
          description: With return_plan and a planned action, horizon actions, the first being u.
          items: {$ref: "#/components/schemas/Action"}
        states:
          type: array
          description: "planner.kind ilqr, with return_plan: the nominal states x̄_0..x̄_H (horizon + 1), predict's rollout of plan from x."
          items: {$ref: "#/components/schemas/State"}
        gains:
          type: array
          description: "planner.kind ilqr, with return_plan: the feedback gains K_t, one nu × nx matrix (rows of the action, columns of the state) per step: u_t = ū_t + K_t·(x − x̄_t)."
          items:
            type: array
            items: {type: array, items: {type: number}}
      example: {u: [1.7], source: planner, model_version: 4, expected_cost: 3.2}
