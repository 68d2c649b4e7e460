-- Access tokens (issue 9). A token itself is never stored: only its lookup prefix (the
-- first 8 hex digits after "shoal_", shown in listings so a person can tell tokens
-- apart) and the SHA-256 of the whole token in hex. A revoked token keeps its row, so
-- the listing says when it was revoked; names are unique among the live ones.
CREATE TABLE tokens (
    id          INTEGER PRIMARY KEY,
    name        TEXT NOT NULL,
    role        TEXT NOT NULL CHECK (role IN ('operator', 'viewer')),
    prefix      TEXT NOT NULL,
    hash        TEXT NOT NULL UNIQUE,
    created_at  TEXT NOT NULL,
    revoked_at  TEXT
);
CREATE UNIQUE INDEX tokens_live_name ON tokens(name) WHERE revoked_at IS NULL;
CREATE INDEX tokens_live_prefix ON tokens(prefix) WHERE revoked_at IS NULL;
