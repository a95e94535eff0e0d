-- adviser study server, schema version 1: sessions, their log lines, the
-- questionnaire answers, and server metadata (the researcher token's hash).

CREATE TABLE meta (
    key   TEXT PRIMARY KEY,
    value TEXT NOT NULL
) STRICT;

CREATE TABLE sessions (
    id                  INTEGER PRIMARY KEY,
    session             TEXT NOT NULL UNIQUE,       -- 128 random bits, hex
    study               TEXT NOT NULL,              -- the study file's id
    participant_id      TEXT NOT NULL,
    platform_study_id   TEXT,                       -- STUDY_ID of the crowdsourcing platform
    platform_session_id TEXT,                       -- SESSION_ID of the crowdsourcing platform
    condition           TEXT NOT NULL,              -- least-limiting, next-move, no-advice
    seed                INTEGER NOT NULL,           -- u64 stored as its i64 bit pattern
    scenario            TEXT NOT NULL,
    tables_hash         TEXT NOT NULL,
    duration_s          INTEGER NOT NULL,
    user_agent          TEXT NOT NULL DEFAULT '',
    created_ms          INTEGER NOT NULL,           -- Unix time, milliseconds
    last_seen_ms        INTEGER NOT NULL,
    stored              INTEGER NOT NULL DEFAULT 0, -- log lines held (header, steps, end)
    ended               INTEGER NOT NULL DEFAULT 0, -- the end line is stored
    steps               INTEGER NOT NULL DEFAULT 0, -- the rest: derived by server-side replay
    violations          INTEGER NOT NULL DEFAULT 0,
    collisions          INTEGER NOT NULL DEFAULT 0,
    human_burgers       INTEGER NOT NULL DEFAULT 0,
    robot_burgers       INTEGER NOT NULL DEFAULT 0,
    advice_shown        INTEGER NOT NULL DEFAULT 0,
    advice_followed     INTEGER NOT NULL DEFAULT 0,
    duration_ms         REAL,                       -- from the end line
    answers             TEXT,                       -- validated questionnaire answers, JSON
    answers_ms          INTEGER,
    finished_ms         INTEGER,
    completion_code     TEXT
) STRICT;

CREATE UNIQUE INDEX sessions_participant ON sessions (study, participant_id);
CREATE INDEX sessions_created ON sessions (created_ms);
-- The balanced assignment's count per condition: finished sessions from the
-- index alone, the few unfinished ones by their last activity. (No column
-- that every log batch updates is indexed, so a batch rewrites one row.)
CREATE INDEX sessions_balance ON sessions (study, condition, finished_ms);

-- Rows are appended in arrival order (rowid), so a commit writes few pages;
-- the index finds one session's lines.
CREATE TABLE lines (
    id   INTEGER PRIMARY KEY,
    sid  INTEGER NOT NULL REFERENCES sessions (id) ON DELETE CASCADE,
    n    INTEGER NOT NULL,                          -- 0 is the header
    text TEXT NOT NULL
) STRICT;

CREATE UNIQUE INDEX lines_session ON lines (sid, n);
