-- Rehearsals (issue 25): a Monte Carlo batch of one plan, queued through the API and
-- flown on shoald's worker threads or under mpirun. Each seed's result is its own row,
-- written as the seed ends, so a job stopped or cut short by a restart keeps what it
-- finished. where_run says how it was flown: 'threads', 'mpi' or 'import'.
CREATE TABLE rehearsals (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    plan_id     INTEGER NOT NULL REFERENCES plans(id) ON DELETE CASCADE,
    runs        INTEGER NOT NULL CHECK (runs >= 1),
    first_seed  INTEGER NOT NULL CHECK (first_seed >= 0),
    faults      TEXT,                   -- the CLI's fault text or NULL
    where_run   TEXT NOT NULL CHECK (where_run IN ('threads', 'mpi', 'import')),
    state       TEXT NOT NULL CHECK (state IN ('queued', 'running', 'stopped', 'finished',
                                               'failed', 'interrupted')),
    created_at  TEXT NOT NULL,
    started_at  TEXT,
    ended_at    TEXT,
    summary     TEXT,                   -- JSON object (the montecarlo summary) or NULL
    error       TEXT
);
CREATE INDEX rehearsals_plan ON rehearsals(plan_id);

CREATE TABLE rehearsal_runs (
    rehearsal_id INTEGER NOT NULL REFERENCES rehearsals(id) ON DELETE CASCADE,
    seed         INTEGER NOT NULL,
    result       TEXT NOT NULL,        -- JSON object (engine/rehearse.h's seed record)
    PRIMARY KEY (rehearsal_id, seed)
) WITHOUT ROWID;
