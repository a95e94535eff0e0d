-- adviser study server, schema version 10 (as PostgreSQL's): the sound
-- condition's sound check before the game. A participant hears a few tones
-- and says how many; `sound_heard` is 1 when a try was right, 0 when the
-- tries ran out (the session then ends as `cannot-take-part`), NULL while
-- trying or when the session has no sound check. `sound_tries_json` keeps
-- every try (the tones played, the answer, the page's audio state).

ALTER TABLE sessions ADD COLUMN sound_tries INTEGER NOT NULL DEFAULT 0;
ALTER TABLE sessions ADD COLUMN sound_heard INTEGER;
ALTER TABLE sessions ADD COLUMN sound_tries_json TEXT;
