-- Schema version 4 (as SQLite's): when the game started (header stored) and finished (end line stored).

ALTER TABLE sessions ADD COLUMN started_ms BIGINT;
ALTER TABLE sessions ADD COLUMN ended_ms BIGINT;
