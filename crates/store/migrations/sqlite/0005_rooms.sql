-- adviser study server, schema version 5: rooms, for studies with several
-- humans per game. A room's log is a crowd log (header, one line per
-- round, end line) held by the room; each seat names the participant's
-- session (which holds its questionnaire, completion and per-human
-- results, and no log lines of its own).

CREATE TABLE rooms (
    id         INTEGER PRIMARY KEY,
    room       TEXT NOT NULL UNIQUE,          -- 128 random bits, hex
    study      TEXT NOT NULL,
    condition  TEXT NOT NULL,
    seed       INTEGER NOT NULL,              -- u64 stored as its i64 bit pattern
    humans     INTEGER NOT NULL,
    pilot      INTEGER NOT NULL DEFAULT 0,
    created_ms INTEGER NOT NULL,              -- matched
    started_ms INTEGER,                       -- the header stored: the clock runs
    ended_ms   INTEGER,                       -- the end line stored
    stored     INTEGER NOT NULL DEFAULT 0     -- log lines held
) STRICT;

CREATE INDEX rooms_balance ON rooms (study, condition);

CREATE TABLE room_seats (
    rid            INTEGER NOT NULL REFERENCES rooms (id) ON DELETE CASCADE,
    seat           INTEGER NOT NULL,          -- 0-based; human seat+1 of the log
    session        TEXT,                      -- the participant's session; NULL: simulated from the start
    participant_id TEXT NOT NULL,
    PRIMARY KEY (rid, seat)
) STRICT;

CREATE UNIQUE INDEX room_seats_session ON room_seats (session);

CREATE TABLE room_lines (
    id   INTEGER PRIMARY KEY,
    rid  INTEGER NOT NULL REFERENCES rooms (id) ON DELETE CASCADE,
    n    INTEGER NOT NULL,                    -- 0 is the header
    text TEXT NOT NULL
) STRICT;

CREATE UNIQUE INDEX room_lines_room ON room_lines (rid, n);
