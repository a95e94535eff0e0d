//! The write requests both backends' writers take: one [`Job`] per request,
//! sent over a channel to the backend's single writer (which groups them
//! into transactions, [`crate::driver`]), and answered through its oneshot
//! once committed. Each job kind carries its own answer type: a backend
//! fills the answer of the job it ran ([`Ask::set`]), and the answer cannot
//! be of another kind.

use tokio::sync::{mpsc, oneshot};

use super::error::StoreError;
use study::outcome::Outcome;
use study::rows::{
    Append, Appended, CheckRecord, Created, DeclineRow, NewRoom, NewSession, RoomAppend, RoomCreated, RoomRow,
    ScenarioVersion, SessionRow, SoundCheck,
};

/// A request of type `R` and its answer of type `A`: filled by the backend
/// that ran it, sent once the transaction holding it committed.
pub(super) struct Ask<R, A> {
    /// What is asked.
    pub(super) req: R,
    answer: Option<A>,
    tx: oneshot::Sender<Result<A, StoreError>>,
}

impl<R, A> Ask<R, A> {
    /// Keep `answer` until the transaction commits (a later run of the same
    /// job, after a rolled-back group, replaces it).
    pub(super) fn set(&mut self, answer: A) {
        self.answer = Some(answer);
    }

    /// Send the answer: `committed` is how the job's transaction ended.
    fn send(self, committed: Result<(), StoreError>) {
        let r = committed.and_then(|()| {
            self.answer.ok_or_else(|| StoreError::Corrupt("a write committed without its answer".into()))
        });
        // The asker may have gone (a dropped request): nothing to tell.
        let _ = self.tx.send(r);
    }
}

/// A questionnaire's answers for a session that has not finished.
pub(super) struct SaveAnswers {
    pub(super) session: String,
    pub(super) json: String,
    pub(super) now_ms: i64,
}

/// The end of a session that has ended and answered, with its code (and
/// `partner-lost` when a partner left its room).
pub(super) struct Finish {
    pub(super) session: String,
    pub(super) code: String,
    pub(super) outcome: Option<Outcome>,
    pub(super) now_ms: i64,
}

/// A try of the comprehension check of a session still open; a failed
/// check (`record.passed == Some(false)`) ends the session with `code`.
pub(super) struct SaveCheck {
    pub(super) session: String,
    pub(super) record: CheckRecord,
    pub(super) code: Option<String>,
    pub(super) now_ms: i64,
}

/// A try of the sound check of a session still open; a check whose tries
/// ran out unheard (`record.heard == Some(false)`) ends the session as
/// `cannot-take-part` with `code`.
pub(super) struct SaveSound {
    pub(super) session: String,
    pub(super) record: SoundCheck,
    pub(super) code: Option<String>,
    pub(super) now_ms: i64,
}

/// An open session ends unfinished (timed out), with its code if any.
pub(super) struct EndAs {
    pub(super) session: String,
    pub(super) outcome: Outcome,
    pub(super) code: Option<String>,
    pub(super) now_ms: i64,
}

/// A participant's withdrawal: the session and its log go.
pub(super) struct Delete {
    pub(super) session: String,
}

/// Every pilot session and pilot room of a study go.
pub(super) struct DeletePilot {
    pub(super) study: String,
}

/// A metadata value, replacing an existing one or not.
pub(super) struct SetMeta {
    pub(super) key: String,
    pub(super) value: String,
    pub(super) replace: bool,
}

/// A whole session copied from another store (`adviser migrate`).
pub(super) struct Import {
    pub(super) row: SessionRow,
    pub(super) lines: Vec<String>,
}

/// A whole room copied from another store (`adviser migrate`): its row,
/// seats and log; its participants' sessions are copied first.
pub(super) struct ImportRoom {
    pub(super) row: RoomRow,
    pub(super) lines: Vec<String>,
}

/// A room whose stored log does not replay: marked failed with `reason`,
/// its participants' open sessions ended as `room-failed` with `code`.
pub(super) struct FailRoom {
    pub(super) room: String,
    pub(super) reason: String,
    pub(super) code: Option<String>,
    pub(super) now_ms: i64,
}

/// Sessions seen now (participants waiting in a room's lobby).
pub(super) struct Touch {
    pub(super) sessions: Vec<String>,
    pub(super) now_ms: i64,
}

/// A version of a study's scenario recorded: inserted if its hash is new
/// to the study (numbered next); with `make_current` an existing one's
/// `current_ms` is moved up to the request's.
pub(super) struct RecordVersion {
    pub(super) version: ScenarioVersion,
    pub(super) make_current: bool,
}

/// One write request and where its answer goes.
pub(super) enum Job {
    Create(Box<Ask<NewSession, Created>>),
    Append(Ask<Append, Appended>),
    Answers(Ask<SaveAnswers, bool>),
    Finish(Ask<Finish, bool>),
    /// The log lines deleted, if the session was there.
    Delete(Ask<Delete, Option<u32>>),
    /// The deleted sessions' keys, sorted.
    DeletePilot(Ask<DeletePilot, Vec<String>>),
    SetMeta(Ask<SetMeta, bool>),
    Import(Box<Ask<Import, bool>>),
    /// `false`: the room key is there already.
    ImportRoom(Box<Ask<ImportRoom, bool>>),
    CreateRoom(Box<Ask<NewRoom, RoomCreated>>),
    AppendRoom(Ask<RoomAppend, Appended>),
    Check(Box<Ask<SaveCheck, bool>>),
    Sound(Box<Ask<SaveSound, bool>>),
    EndAs(Ask<EndAs, bool>),
    /// Declined consent: the new row's id.
    Decline(Box<Ask<DeclineRow, i64>>),
    /// The sessions ended (those open).
    FailRoom(Ask<FailRoom, u32>),
    /// The sessions found.
    Touch(Ask<Touch, u32>),
    /// The version as stored (its number; its `current_ms` after the write).
    Version(Box<Ask<RecordVersion, ScenarioVersion>>),
}

impl Job {
    /// Send the job its answer, or the failure of its transaction.
    pub(super) fn answer(self, committed: Result<(), StoreError>) {
        match self {
            Job::Create(a) => (*a).send(committed),
            Job::Append(a) => a.send(committed),
            Job::Answers(a) => a.send(committed),
            Job::Finish(a) => a.send(committed),
            Job::Delete(a) => a.send(committed),
            Job::DeletePilot(a) => a.send(committed),
            Job::SetMeta(a) => a.send(committed),
            Job::Import(a) => (*a).send(committed),
            Job::ImportRoom(a) => (*a).send(committed),
            Job::CreateRoom(a) => (*a).send(committed),
            Job::AppendRoom(a) => a.send(committed),
            Job::Check(a) => (*a).send(committed),
            Job::Sound(a) => (*a).send(committed),
            Job::EndAs(a) => a.send(committed),
            Job::Decline(a) => (*a).send(committed),
            Job::FailRoom(a) => a.send(committed),
            Job::Touch(a) => a.send(committed),
            Job::Version(a) => (*a).send(committed),
        }
    }

    /// The job deletes participant data.
    pub(super) fn deletes(&self) -> bool {
        matches!(self, Job::Delete(_) | Job::DeletePilot(_))
    }
}

/// The sending end of a backend's writer (cheap to clone): one method per write.
#[derive(Clone)]
pub(super) struct Writer(mpsc::UnboundedSender<Job>);

impl Writer {
    /// A writer handle and the receiving end its writer drains.
    pub(super) fn new() -> (Writer, mpsc::UnboundedReceiver<Job>) {
        let (tx, rx) = mpsc::unbounded_channel();
        (Writer(tx), rx)
    }

    async fn send<R, A>(&self, req: R, kind: fn(Ask<R, A>) -> Job) -> Result<A, StoreError> {
        let (tx, rx) = oneshot::channel();
        self.0.send(kind(Ask { req, answer: None, tx })).map_err(|_| StoreError::WriterGone)?;
        rx.await.map_err(|_| StoreError::WriterGone)?
    }

    pub(super) async fn create_session(&self, n: NewSession) -> Result<Created, StoreError> {
        self.send(n, |a| Job::Create(Box::new(a))).await
    }

    pub(super) async fn append(&self, a: Append) -> Result<Appended, StoreError> {
        self.send(a, Job::Append).await
    }

    pub(super) async fn save_answers(&self, session: &str, json: String, now_ms: i64) -> Result<bool, StoreError> {
        self.send(SaveAnswers { session: session.to_string(), json, now_ms }, Job::Answers).await
    }

    pub(super) async fn finish(
        &self,
        session: &str,
        code: &str,
        outcome: Option<Outcome>,
        now_ms: i64,
    ) -> Result<bool, StoreError> {
        self.send(Finish { session: session.to_string(), code: code.to_string(), outcome, now_ms }, Job::Finish).await
    }

    pub(super) async fn save_check(
        &self,
        session: &str,
        record: CheckRecord,
        code: Option<String>,
        now_ms: i64,
    ) -> Result<bool, StoreError> {
        let req = SaveCheck { session: session.to_string(), record, code, now_ms };
        self.send(req, |a| Job::Check(Box::new(a))).await
    }

    pub(super) async fn save_sound(
        &self,
        session: &str,
        record: SoundCheck,
        code: Option<String>,
        now_ms: i64,
    ) -> Result<bool, StoreError> {
        let req = SaveSound { session: session.to_string(), record, code, now_ms };
        self.send(req, |a| Job::Sound(Box::new(a))).await
    }

    pub(super) async fn end_as(
        &self,
        session: &str,
        outcome: Outcome,
        code: Option<String>,
        now_ms: i64,
    ) -> Result<bool, StoreError> {
        self.send(EndAs { session: session.to_string(), outcome, code, now_ms }, Job::EndAs).await
    }

    pub(super) async fn fail_room(
        &self,
        room: &str,
        reason: &str,
        code: Option<String>,
        now_ms: i64,
    ) -> Result<u32, StoreError> {
        let req = FailRoom { room: room.to_string(), reason: reason.to_string(), code, now_ms };
        self.send(req, Job::FailRoom).await
    }

    pub(super) async fn touch(&self, sessions: Vec<String>, now_ms: i64) -> Result<u32, StoreError> {
        self.send(Touch { sessions, now_ms }, Job::Touch).await
    }

    pub(super) async fn decline(&self, row: DeclineRow) -> Result<i64, StoreError> {
        self.send(row, |a| Job::Decline(Box::new(a))).await
    }

    pub(super) async fn delete(&self, session: &str) -> Result<Option<u32>, StoreError> {
        self.send(Delete { session: session.to_string() }, Job::Delete).await
    }

    pub(super) async fn delete_pilot(&self, study: &str) -> Result<Vec<String>, StoreError> {
        self.send(DeletePilot { study: study.to_string() }, Job::DeletePilot).await
    }

    pub(super) async fn set_meta(&self, key: &str, value: &str, replace: bool) -> Result<bool, StoreError> {
        self.send(SetMeta { key: key.to_string(), value: value.to_string(), replace }, Job::SetMeta).await
    }

    pub(super) async fn create_room(&self, n: NewRoom) -> Result<RoomCreated, StoreError> {
        self.send(n, |a| Job::CreateRoom(Box::new(a))).await
    }

    pub(super) async fn append_room(&self, a: RoomAppend) -> Result<Appended, StoreError> {
        self.send(a, Job::AppendRoom).await
    }

    pub(super) async fn import(&self, row: SessionRow, lines: Vec<String>) -> Result<bool, StoreError> {
        self.send(Import { row, lines }, |a| Job::Import(Box::new(a))).await
    }

    pub(super) async fn record_version(
        &self,
        version: ScenarioVersion,
        make_current: bool,
    ) -> Result<ScenarioVersion, StoreError> {
        self.send(RecordVersion { version, make_current }, |a| Job::Version(Box::new(a))).await
    }

    pub(super) async fn import_room(&self, row: RoomRow, lines: Vec<String>) -> Result<bool, StoreError> {
        self.send(ImportRoom { row, lines }, |a| Job::ImportRoom(Box::new(a))).await
    }
}
