-- adviser study server, schema version 6: how a session ended when it did
-- not simply finish (failed the comprehension check, timed out: both
-- unfinished; partner lost: finished), the comprehension check's record,
-- and participants who declined consent (no session: a table of their own).

ALTER TABLE sessions ADD COLUMN outcome TEXT;                  -- NULL: open, or finished
ALTER TABLE sessions ADD COLUMN outcome_ms INTEGER;
ALTER TABLE sessions ADD COLUMN check_tries INTEGER NOT NULL DEFAULT 0;
ALTER TABLE sessions ADD COLUMN check_passed INTEGER;          -- NULL: still trying (or no check)
ALTER TABLE sessions ADD COLUMN check_first_right INTEGER NOT NULL DEFAULT 0;
ALTER TABLE sessions ADD COLUMN check_answers TEXT;            -- the last try's answers, JSON

CREATE TABLE declines (
    id                  INTEGER PRIMARY KEY,
    study               TEXT NOT NULL,
    participant_id      TEXT NOT NULL,
    platform_study_id   TEXT,
    platform_session_id TEXT,
    user_agent          TEXT NOT NULL DEFAULT '',
    created_ms          INTEGER NOT NULL,
    pilot               INTEGER NOT NULL DEFAULT 0,
    completion_code     TEXT
) STRICT;

CREATE INDEX declines_study ON declines (study, id);

-- A room whose stored log does not replay cannot go on: why (its
-- participants' sessions end as room-failed).
ALTER TABLE rooms ADD COLUMN failed TEXT;
