-- 0001_init.sql — the first schema of the shoald store (server/db.c applies it in one
-- transaction and records it in schema_version, which db.c itself creates).
--
-- Conventions: ids are INTEGER PRIMARY KEY AUTOINCREMENT where the API hands them out,
-- so an id is never reused after a delete; *_at columns are ISO 8601 UTC text with
-- milliseconds ("2024-12-13T20:11:05.123Z", set by db.c); t_s is simulated seconds
-- since the run's start; JSON columns hold compact or pretty JSON text that db.c has
-- checked. Deleting a mission cascades through its revisions, plans, runs and the
-- runs' rows (db.c refuses while a run is active).

CREATE TABLE missions (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    name        TEXT NOT NULL,
    revision    INTEGER NOT NULL CHECK (revision >= 1),  -- the present one
    created_at  TEXT NOT NULL,
    updated_at  TEXT NOT NULL
);

-- Every revision of every mission, the present one included.
CREATE TABLE mission_revisions (
    mission_id  INTEGER NOT NULL REFERENCES missions(id) ON DELETE CASCADE,
    revision    INTEGER NOT NULL CHECK (revision >= 1),
    document    TEXT NOT NULL,
    created_at  TEXT NOT NULL,
    PRIMARY KEY (mission_id, revision)
);

-- A plan belongs to the revision it was planned from.
CREATE TABLE plans (
    id                INTEGER PRIMARY KEY AUTOINCREMENT,
    mission_id        INTEGER NOT NULL,
    mission_revision  INTEGER NOT NULL,
    created_at        TEXT NOT NULL,
    summary           TEXT NOT NULL,   -- JSON object: the plan's figures
    plan              TEXT NOT NULL,   -- JSON object: the whole plan document
    FOREIGN KEY (mission_id, mission_revision)
        REFERENCES mission_revisions(mission_id, revision) ON DELETE CASCADE
);
CREATE INDEX plans_mission ON plans(mission_id, mission_revision);

CREATE TABLE runs (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    plan_id     INTEGER NOT NULL REFERENCES plans(id) ON DELETE CASCADE,
    seed        INTEGER NOT NULL CHECK (seed >= 0),
    time_scale  REAL NOT NULL,          -- × real time; 0 as fast as it goes
    rate_hz     REAL NOT NULL,          -- telemetry rate
    faults      TEXT,                   -- JSON or NULL
    state       TEXT NOT NULL CHECK (state IN ('queued', 'running', 'paused', 'stopped',
                                               'finished', 'failed', 'interrupted')),
    created_at  TEXT NOT NULL,
    started_at  TEXT,                   -- first entry into running
    ended_at    TEXT,                   -- entry into a final state
    summary     TEXT,                   -- JSON object or NULL
    error       TEXT
);
CREATE INDEX runs_plan ON runs(plan_id);
CREATE INDEX runs_state ON runs(state);

-- Ordered per run by seq, which the run hands out.
CREATE TABLE events (
    run_id   INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    seq      INTEGER NOT NULL,
    t_s      REAL NOT NULL,
    kind     TEXT NOT NULL,
    vehicle  INTEGER NOT NULL,          -- -1: not about one vehicle
    body     TEXT,                      -- JSON object or NULL
    PRIMARY KEY (run_id, seq)
);

-- Vehicle relays that push telemetry of real vehicles.
CREATE TABLE relays (
    name          TEXT PRIMARY KEY,
    created_at    TEXT NOT NULL,
    last_seen_at  TEXT NOT NULL,
    frames        INTEGER NOT NULL DEFAULT 0 CHECK (frames >= 0)
);

-- Telemetry of a simulated run (run_id) or of a relay (relay), never both. The partial
-- indexes serve one vehicle's range, all vehicles' range (by t_s, vehicle) and a
-- relay's range without indexing the other kind's rows.
CREATE TABLE telemetry (
    id       INTEGER PRIMARY KEY,
    run_id   INTEGER REFERENCES runs(id) ON DELETE CASCADE,
    relay    TEXT REFERENCES relays(name) ON DELETE CASCADE,
    t_s      REAL NOT NULL,
    vehicle  INTEGER NOT NULL,
    body     TEXT,                      -- JSON object or NULL
    CHECK ((run_id IS NULL) <> (relay IS NULL))
);
CREATE INDEX telemetry_run_vehicle ON telemetry(run_id, vehicle, t_s) WHERE run_id IS NOT NULL;
CREATE INDEX telemetry_run_time ON telemetry(run_id, t_s, vehicle) WHERE run_id IS NOT NULL;
CREATE INDEX telemetry_relay_time ON telemetry(relay, t_s) WHERE relay IS NOT NULL;

-- Where a vehicle of a run saw something (WGS84 degrees), and whether it documented it.
CREATE TABLE contacts (
    id          INTEGER PRIMARY KEY,
    run_id      INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
    t_s         REAL NOT NULL,
    vehicle     INTEGER NOT NULL,
    lon         REAL NOT NULL,
    lat         REAL NOT NULL,
    object      TEXT,
    documented  INTEGER NOT NULL CHECK (documented IN (0, 1))
);
CREATE INDEX contacts_run_time ON contacts(run_id, t_s);
