-- Schema version 5 (as SQLite's): rooms of studies with several humans,
-- their seats (each naming a participant's session, or simulated) and
-- their logs.

CREATE TABLE rooms (
    id         BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
    room       TEXT NOT NULL UNIQUE,
    study      TEXT NOT NULL,
    condition  TEXT NOT NULL,
    seed       BIGINT NOT NULL,
    humans     INTEGER NOT NULL,
    pilot      BOOLEAN NOT NULL DEFAULT FALSE,
    created_ms BIGINT NOT NULL,
    started_ms BIGINT,
    ended_ms   BIGINT,
    stored     INTEGER NOT NULL DEFAULT 0
);

CREATE INDEX rooms_balance ON rooms (study, condition);

CREATE TABLE room_seats (
    rid            BIGINT NOT NULL REFERENCES rooms (id) ON DELETE CASCADE,
    seat           INTEGER NOT NULL,
    session        TEXT,
    participant_id TEXT NOT NULL,
    PRIMARY KEY (rid, seat)
);

CREATE UNIQUE INDEX room_seats_session ON room_seats (session);

CREATE TABLE room_lines (
    rid  BIGINT NOT NULL REFERENCES rooms (id) ON DELETE CASCADE,
    n    INTEGER NOT NULL,
    text TEXT NOT NULL,
    PRIMARY KEY (rid, n)
);
