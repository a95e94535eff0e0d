-- Schema version 10 (as SQLite's): the sound condition's sound check
-- before the game (tries, heard or not, every try as JSON).

ALTER TABLE sessions ADD COLUMN sound_tries INTEGER NOT NULL DEFAULT 0;
ALTER TABLE sessions ADD COLUMN sound_heard BOOLEAN;
ALTER TABLE sessions ADD COLUMN sound_tries_json TEXT;
