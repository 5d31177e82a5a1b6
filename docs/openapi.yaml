openapi: 3.0.3
info:
  title: twin serve, the remote testbed
  version: "1"
  description: |
    Submit an experiment (a testbed-style Python script with its files, or a
    twin scene), follow it through verification, the queue and its run, and
    download its results. Served by `twin serve` (crate `twin-serve`).

    Every request but `POST /api/login` is authenticated: send
    `Authorization: Bearer <token>` (tokens come from `twin serve user add`),
    or the `twin_token` cookie that `POST /api/login` sets for the web page.
    A cookie-authenticated request that changes something (POST) must also
    carry `X-Twin-Request: 1`.

    Errors are JSON: `{"error": code, "field": name (when a field is at fault),
    "message": text, "retry_after_s": n (429 only)}`.

    An experiment's states: `submitted -> verifying -> queued -> running ->
    done | failed`, `verifying -> rejected | failed`, any non-final state
    `-> cancelled`; after a server restart `verifying -> submitted` and
    `running -> queued` (at its place in the queue). Every change is recorded
    with its time (`transitions`).
servers:
  - url: http://127.0.0.1:8080
security:
  - bearer: []
  - cookie: []
paths:
  /api/login:
    post:
      summary: Check a token and keep it in an HttpOnly session cookie (the web page)
      security: []
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [token]
              properties:
                token: {type: string}
      responses:
        "200":
          description: Logged in; `Set-Cookie` holds the session
          content:
            application/json:
              schema: {$ref: "#/components/schemas/User"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /api/logout:
    post:
      summary: Forget the session cookie
      security: []
      responses:
        "204": {description: Logged out}
  /api/me:
    get:
      summary: The caller
      responses:
        "200":
          description: The caller
          content:
            application/json:
              schema: {$ref: "#/components/schemas/User"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /api/experiments:
    get:
      summary: "The caller's experiments, newest first (an admin's: everyone's)"
      parameters:
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 1000, default: 100}}
      responses:
        "200":
          description: Experiments
          content:
            application/json:
              schema:
                type: object
                properties:
                  experiments:
                    type: array
                    items: {$ref: "#/components/schemas/Experiment"}
        "401": {$ref: "#/components/responses/Unauthorized"}
    post:
      summary: Submit an experiment
      description: |
        A script (`script`, .py) with `robots` and `duration_s`, optional
        extra files (`files`, repeated, plain file names) and/or a zip of
        them (`bundle`, unpacked next to the script); or a scene (`scene`,
        .toml) that declares its own robots, duration and barriers. Checked
        at once: the script compiles, robots 1-50, duration at most 900 s,
        files within the limits (per file, count, a bundle's unpacked total).
        Limited per user (`limits.submission_burst`,
        `limits.submissions_per_minute`, `limits.max_active_per_user`).
      requestBody:
        required: true
        content:
          multipart/form-data:
            schema:
              type: object
              properties:
                script: {type: string, format: binary, description: "the main script (.py)"}
                scene: {type: string, format: binary, description: "or a scene (.toml)"}
                files:
                  type: array
                  items: {type: string, format: binary}
                  description: extra files, put next to the script
                bundle: {type: string, format: binary, description: "a zip of extra files (no folders)"}
                robots: {type: integer, minimum: 1, maximum: 50}
                duration_s: {type: number, exclusiveMinimum: true, minimum: 0, maximum: 900}
                api: {type: string, enum: [v1, v2], description: "rps generation (default: detected)"}
                barriers:
                  type: string
                  enum: ["on", "off"]
                  default: "on"
                  description: |
                    off: run without the twin's online barriers; then the
                    verification (at least 50 runs) must say it may
                    (E[S] > 0 and every E[s_i] > 0), else it is rejected.
                    For a scene, its `[safety] enabled` says it.
                seed: {type: integer, minimum: 0, description: "the run's seed"}
                name: {type: string, maxLength: 100}
      responses:
        "201":
          description: Stored, state `submitted`; `Location` names it
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Experiment"}
        "400": {$ref: "#/components/responses/BadField"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "429": {$ref: "#/components/responses/TooMany"}
  /api/experiments/{id}:
    parameters: [{$ref: "#/components/parameters/Id"}]
    get:
      summary: One experiment with its history and files
      responses:
        "200":
          description: The experiment
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Detail"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/experiments/{id}/cancel:
    parameters: [{$ref: "#/components/parameters/Id"}]
    post:
      summary: Cancel (its owner or an admin); waiting ones at once, working ones are stopped
      responses:
        "202":
          description: Cancelled, or being stopped (`cancel_requested`)
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Experiment"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: Already final, content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/experiments/{id}/events:
    parameters: [{$ref: "#/components/parameters/Id"}]
    get:
      summary: Server-sent events of its state, from now to its final state
      responses:
        "200":
          description: "`event: state` with `data: {id, state, at, reason}`; the stream ends after a final state"
          content:
            text/event-stream:
              schema: {type: string}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/events:
    get:
      summary: Server-sent events of every experiment the caller may see
      responses:
        "200":
          description: "`event: state` as above; `event: resync` when the client fell behind (read again)"
          content:
            text/event-stream:
              schema: {type: string}
  /api/experiments/{id}/files:
    parameters: [{$ref: "#/components/parameters/Id"}]
    get:
      summary: Its downloadable files
      responses:
        "200":
          description: Files
          content:
            application/json:
              schema:
                type: object
                properties:
                  files: {type: array, items: {$ref: "#/components/schemas/File"}}
                  archive: {type: string}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/experiments/{id}/files/{path}:
    parameters:
      - {$ref: "#/components/parameters/Id"}
      - name: path
        in: path
        required: true
        description: a path the file list gives (e.g. result/run.mp4)
        schema: {type: string}
    get:
      summary: One file (ranges supported)
      description: |
        `settings.json`; `upload/` (the script or scene and its files);
        `verification/` (`verification.json`, `verdict.json`, `verify.log`);
        `result/` (`summary.json`, `log.txt`, `data/...`, `run.mcap`,
        `run.rrd`, `run.mp4`, `figure.png`, `run.log`).
      responses:
        "200": {description: The file}
        "206": {description: The range asked for}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/experiments/{id}/archive:
    parameters: [{$ref: "#/components/parameters/Id"}]
    get:
      summary: Every file in one zip (under the folder `<id>/`)
      responses:
        "200":
          description: The zip
          content:
            application/zip:
              schema: {type: string, format: binary}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/queue:
    get:
      summary: Everything not final, in the order it is taken (admins)
      responses:
        "200":
          description: The queue
          content:
            application/json:
              schema:
                type: object
                properties:
                  experiments: {type: array, items: {$ref: "#/components/schemas/Experiment"}}
                  running: {type: integer}
                  queued: {type: integer}
                  verifying: {type: integer}
                  submitted: {type: integer}
                  workers: {type: integer}
                  verifiers: {type: integer}
        "403": {$ref: "#/components/responses/Forbidden"}
components:
  securitySchemes:
    bearer: {type: http, scheme: bearer}
    cookie: {type: apiKey, in: cookie, name: twin_token}
  parameters:
    Id:
      name: id
      in: path
      required: true
      schema: {type: string, pattern: "^[0-9a-f]{32}$"}
  responses:
    Unauthorized:
      description: "No token, or not a valid one (`WWW-Authenticate: Bearer`)"
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Forbidden:
      description: Not for this caller (admins only; or a cookie request without X-Twin-Request)
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    NotFound:
      description: No such experiment or file, or not the caller's (the two are not told apart)
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    BadField:
      description: A field is wrong; `field` names it
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    TooLarge:
      description: Over an upload limit; `field` names the file's field
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    TooMany:
      description: Rate limit (`Retry-After`) or too many active experiments
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
  schemas:
    Error:
      type: object
      required: [error, message]
      properties:
        error: {type: string, example: invalid_field}
        field: {type: string, example: robots}
        message: {type: string, example: "robots must be 1 to 50, not 51"}
        retry_after_s: {type: integer}
    User:
      type: object
      properties:
        name: {type: string}
        role: {type: string, enum: [user, admin]}
    State:
      type: string
      enum: [submitted, verifying, queued, running, done, failed, rejected, cancelled]
    Settings:
      type: object
      properties:
        kind: {type: string, enum: [script, scene]}
        main: {type: string}
        files: {type: array, items: {type: string}}
        robots: {type: integer}
        duration_s: {type: number}
        api: {type: string, enum: [v1, v2]}
        barriers: {type: boolean}
        seed: {type: integer, nullable: true}
        mixed: {type: boolean, description: "a scene with physical robots (runs through hwbridge)"}
    Verdict:
      type: object
      description: The service's decision on the Monte Carlo verification
      properties:
        accepted: {type: boolean}
        rejections: {type: array, items: {type: string}}
        runs: {type: integer}
        barriers_off_requested: {type: boolean}
        may_run_without_barriers: {type: boolean}
        verification_reasons: {type: array, items: {type: string}}
        expected_damage_j: {type: number}
        expected_safety_score: {type: number}
        robots:
          type: array
          items:
            type: object
            properties:
              id: {type: integer}
              expected_damage_j: {type: number}
              expected_safety_score: {type: number}
        outside_boundaries_per_run: {type: number}
        too_close_per_run: {type: number}
        runs_with_damage: {type: integer}
        min_pair_distance_m: {type: number, nullable: true}
    Outcome:
      type: object
      description: The run's digest (from result/summary.json)
      properties:
        steps: {type: integer}
        sim_time_s: {type: number}
        damage_j: {type: number}
        safety_score: {type: number}
        may_run_without_barriers: {type: boolean}
        min_pair_distance_m: {type: number, nullable: true}
        robots:
          type: array
          items:
            type: object
            properties:
              id: {type: integer}
              damage_j: {type: number}
              safety_score: {type: number}
        checks: {type: object, additionalProperties: {type: integer}}
        verdict: {type: string}
        script:
          type: object
          nullable: true
          properties:
            iterations: {type: integer}
            message: {type: string}
    Experiment:
      type: object
      properties:
        id: {type: string}
        name: {type: string}
        owner: {type: string}
        state: {$ref: "#/components/schemas/State"}
        reason: {type: string, nullable: true}
        submitted_at: {type: string, format: date-time}
        updated_at: {type: string, format: date-time}
        settings: {$ref: "#/components/schemas/Settings"}
        queue_position: {type: integer, nullable: true, description: "1: next to run (queued only)"}
        attempts: {type: integer}
        cancel_requested: {type: boolean}
        verdict: {allOf: [{$ref: "#/components/schemas/Verdict"}], nullable: true}
        outcome: {allOf: [{$ref: "#/components/schemas/Outcome"}], nullable: true}
        links:
          type: object
          properties:
            self: {type: string}
            files: {type: string}
            archive: {type: string}
            events: {type: string}
            cancel: {type: string}
    Detail:
      allOf:
        - {$ref: "#/components/schemas/Experiment"}
        - type: object
          properties:
            transitions:
              type: array
              items:
                type: object
                properties:
                  from: {allOf: [{$ref: "#/components/schemas/State"}], nullable: true}
                  to: {$ref: "#/components/schemas/State"}
                  at: {type: string, format: date-time}
                  reason: {type: string, nullable: true}
            files: {type: array, items: {$ref: "#/components/schemas/File"}}
    File:
      type: object
      properties:
        path: {type: string, example: result/run.mp4}
        bytes: {type: integer}
        url: {type: string}
