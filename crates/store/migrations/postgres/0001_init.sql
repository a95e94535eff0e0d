-- adviser study server on PostgreSQL, schema version 1: the same tables as
-- SQLite's version 1 (sessions, their log lines, server metadata), in
-- PostgreSQL's types. Version N means the same schema on both backends.

CREATE TABLE meta (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
);

CREATE TABLE sessions (
    id                  BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    session             TEXT NOT NULL UNIQUE,        -- 128 random bits, hex
    study               TEXT NOT NULL,               -- the study file's id
    participant_id      TEXT NOT NULL,
    platform_study_id   TEXT,
    platform_session_id TEXT,
    condition           TEXT NOT NULL,
    seed                BIGINT NOT NULL,             -- u64 stored as its i64 bit pattern
    scenario            TEXT NOT NULL,
    tables_hash         TEXT NOT NULL,
    duration_s          INTEGER NOT NULL,
    user_agent          TEXT NOT NULL DEFAULT '',
    created_ms          BIGINT NOT NULL,             -- Unix time, milliseconds
    last_seen_ms        BIGINT NOT NULL,
    stored              INTEGER NOT NULL DEFAULT 0,  -- log lines held (header, steps, end)
    ended               BOOLEAN NOT NULL DEFAULT FALSE,
    steps               INTEGER NOT NULL DEFAULT 0,  -- the rest: derived by server-side replay
    violations          INTEGER NOT NULL DEFAULT 0,
    collisions          INTEGER NOT NULL DEFAULT 0,
    human_burgers       INTEGER NOT NULL DEFAULT 0,
    robot_burgers       INTEGER NOT NULL DEFAULT 0,
    advice_shown        INTEGER NOT NULL DEFAULT 0,
    advice_followed     INTEGER NOT NULL DEFAULT 0,
    duration_ms         DOUBLE PRECISION,
    answers             TEXT,
    answers_ms          BIGINT,
    finished_ms         BIGINT,
    completion_code     TEXT
);

CREATE UNIQUE INDEX sessions_participant ON sessions (study, participant_id);
CREATE INDEX sessions_created ON sessions (created_ms);
CREATE INDEX sessions_balance ON sessions (study, condition, finished_ms);

-- One session's lines are found by the primary key; a session's appends
-- never touch another session's rows.
CREATE TABLE lines (
    sid  BIGINT NOT NULL REFERENCES sessions (id) ON DELETE CASCADE,
    n    INTEGER NOT NULL,                           -- 0 is the header
    text TEXT NOT NULL,
    PRIMARY KEY (sid, n)
);
