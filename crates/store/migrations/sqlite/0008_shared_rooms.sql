-- adviser study server, schema version 8 (as PostgreSQL's): a room's
-- runner and lease, and the lobby table, for several instances on one
-- PostgreSQL database. An SQLite store has one instance: its rooms have no
-- runner and its lobby table stays empty, but the schema is the same.

ALTER TABLE rooms ADD COLUMN runner TEXT;
ALTER TABLE rooms ADD COLUMN lease_until_ms INTEGER;

CREATE INDEX rooms_open ON rooms (study) WHERE ended_ms IS NULL AND failed IS NULL;

CREATE TABLE lobby (
    session        TEXT PRIMARY KEY,
    study          TEXT NOT NULL,
    participant_id TEXT NOT NULL,
    pilot          INTEGER NOT NULL,
    forced         TEXT,
    since_ms       INTEGER NOT NULL,
    seen_ms        INTEGER NOT NULL,
    instance       TEXT NOT NULL
);

CREATE INDEX lobby_study ON lobby (study, since_ms);
