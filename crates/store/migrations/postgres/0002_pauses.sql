-- Schema version 2 (as SQLite's): pauses of the game clock, derived from the stored log.

ALTER TABLE sessions ADD COLUMN pauses INTEGER NOT NULL DEFAULT 0;
ALTER TABLE sessions ADD COLUMN paused_ms DOUBLE PRECISION NOT NULL DEFAULT 0;
