-- adviser study server, schema version 2: pauses of the game clock (the
-- page was hidden or the game lost focus), derived from the stored log.

ALTER TABLE sessions ADD COLUMN pauses INTEGER NOT NULL DEFAULT 0;
ALTER TABLE sessions ADD COLUMN paused_ms REAL NOT NULL DEFAULT 0;
