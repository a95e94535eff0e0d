//! Integration tests of the study server: a real server on 127.0.0.1:0 with a
//! real SQLite file in a temporary folder, driven over HTTP; the store's own
//! suite against SQLite and PostgreSQL; several instances on one PostgreSQL
//! database.

mod api;
mod backups;
mod bad_input;
mod dashboard;
mod docs;
mod exports;
mod hardening;
mod instances;
mod languages;
mod outcomes;
mod questionnaires;
mod retries;
mod rooms;
mod shared_rooms;
mod signals;
mod sound_check;
mod store;
mod studio;
mod support;
