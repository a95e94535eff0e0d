-- adviser study server, schema version 3: pilot sessions (started from a
-- signed pilot link), kept out of balance, counts and max_participants.

ALTER TABLE sessions ADD COLUMN pilot INTEGER NOT NULL DEFAULT 0;
