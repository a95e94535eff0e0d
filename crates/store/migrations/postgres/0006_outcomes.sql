-- Schema version 6 (as SQLite's): how a session ended when it did not
-- simply finish, the comprehension check's record, and declined consents.

ALTER TABLE sessions ADD COLUMN outcome TEXT;
ALTER TABLE sessions ADD COLUMN outcome_ms BIGINT;
ALTER TABLE sessions ADD COLUMN check_tries INTEGER NOT NULL DEFAULT 0;
ALTER TABLE sessions ADD COLUMN check_passed BOOLEAN;
ALTER TABLE sessions ADD COLUMN check_first_right INTEGER NOT NULL DEFAULT 0;
ALTER TABLE sessions ADD COLUMN check_answers TEXT;

CREATE TABLE declines (
    id                  BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    study               TEXT NOT NULL,
    participant_id      TEXT NOT NULL,
    platform_study_id   TEXT,
    platform_session_id TEXT,
    user_agent          TEXT NOT NULL DEFAULT '',
    created_ms          BIGINT NOT NULL,
    pilot               BOOLEAN NOT NULL DEFAULT FALSE,
    completion_code     TEXT
);

CREATE INDEX declines_study ON declines (study, id);

-- A room whose stored log does not replay cannot go on: why (its
-- participants' sessions end as room-failed).
ALTER TABLE rooms ADD COLUMN failed TEXT;
