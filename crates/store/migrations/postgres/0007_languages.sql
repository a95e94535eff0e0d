-- adviser study server, schema version 7: the language each participant
-- was shown (a study file's `language` / `languages`). NULL: a session
-- stored before languages, which was English.

ALTER TABLE sessions ADD COLUMN language TEXT;
