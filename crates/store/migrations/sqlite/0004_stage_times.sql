-- adviser study server, schema version 4: when each stage of the flow was
-- reached (the log header stored: the game started; the end line stored:
-- the game finished), for the researcher page's funnel.

ALTER TABLE sessions ADD COLUMN started_ms INTEGER;
ALTER TABLE sessions ADD COLUMN ended_ms INTEGER;
