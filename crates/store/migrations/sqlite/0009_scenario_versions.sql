-- adviser study server, schema version 9 (as PostgreSQL's): the versions
-- of a study's scenario, kept by the hash of their tables. The study
-- file's scenario is recorded when the server starts with it; the studio's
-- "publish" adds one. The newest `current_ms` is the one new sessions get;
-- a session keeps the version it began with (its `tables_hash`). `number`
-- counts a study's versions in the order they were first recorded. A room
-- keeps its version too (`rooms.tables_hash`; NULL: a room stored before
-- schema 9, which plays the study file's scenario).

CREATE TABLE scenario_versions (
    study         TEXT NOT NULL,
    tables_hash   TEXT NOT NULL,
    number        INTEGER NOT NULL,
    scenario      TEXT NOT NULL,
    scenario_toml TEXT NOT NULL,
    origin        TEXT NOT NULL,
    recorded_ms   INTEGER NOT NULL,
    current_ms    INTEGER NOT NULL,
    PRIMARY KEY (study, tables_hash),
    UNIQUE (study, number)
);

ALTER TABLE rooms ADD COLUMN tables_hash TEXT;
