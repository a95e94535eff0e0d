-- Schema version 8 (as SQLite's): rooms across several instances on one
-- database. A room's runner (the instance that runs its rounds) holds a
-- lease it renews; another instance takes the room once the lease has
-- run out. The lobby is one table for the study: each instance keeps its
-- waiting participants' rows fresh, and whichever instance matches takes
-- rows from every instance.

ALTER TABLE rooms ADD COLUMN runner TEXT;
ALTER TABLE rooms ADD COLUMN lease_until_ms BIGINT;

CREATE INDEX rooms_open ON rooms (study) WHERE ended_ms IS NULL AND failed IS NULL;

CREATE TABLE lobby (
    session        TEXT PRIMARY KEY,
    study          TEXT NOT NULL,
    participant_id TEXT NOT NULL,
    pilot          BOOLEAN NOT NULL,
    forced         TEXT,
    since_ms       BIGINT NOT NULL,
    seen_ms        BIGINT NOT NULL,
    instance       TEXT NOT NULL
);

CREATE INDEX lobby_study ON lobby (study, since_ms);
