-- Schema version 3 (as SQLite's): pilot sessions, kept out of balance, counts and max_participants.

ALTER TABLE sessions ADD COLUMN pilot BOOLEAN NOT NULL DEFAULT FALSE;
