//! The write requests both backends' writers take: one `Job` per request,
//! sent over a channel to the backend's single writer (which groups them
//! into transactions), and answered through its oneshot once committed.

use tokio::sync::{mpsc, oneshot};

use super::error::StoreError;
use study::rows::{Append, Appended, Created, NewRoom, NewSession, RoomAppend, RoomCreated, SessionRow};

/// One write request and where its answer goes.
pub(super) enum Job {
    Create(Box<NewSession>, oneshot::Sender<Result<Created, StoreError>>),
    Append(Append, oneshot::Sender<Result<Appended, StoreError>>),
    Answers(String, String, i64, oneshot::Sender<Result<bool, StoreError>>),
    Finish(String, String, i64, oneshot::Sender<Result<bool, StoreError>>),
    Delete(String, oneshot::Sender<Result<Option<u32>, StoreError>>),
    DeletePilot(String, oneshot::Sender<Result<Vec<String>, StoreError>>),
    SetMeta(String, String, bool, oneshot::Sender<Result<bool, StoreError>>),
    Import(Box<(SessionRow, Vec<String>)>, oneshot::Sender<Result<bool, StoreError>>),
    CreateRoom(Box<NewRoom>, oneshot::Sender<Result<RoomCreated, StoreError>>),
    AppendRoom(RoomAppend, oneshot::Sender<Result<Appended, StoreError>>),
}

/// What a job gave, before its answer is sent (after the commit).
pub(super) enum Done {
    Created(Box<Created>),
    Appended(Appended),
    Flag(bool),
    Count(Option<u32>),
    Keys(Vec<String>),
    Room(Box<RoomCreated>),
}

/// Send `job` its answer.
pub(super) fn reply(job: Job, r: Result<Done, StoreError>) {
    match (job, r) {
        (Job::Create(_, tx), Ok(Done::Created(c))) => drop(tx.send(Ok(*c))),
        (Job::Create(_, tx), Err(e)) => drop(tx.send(Err(e))),
        (Job::Append(_, tx), Ok(Done::Appended(a))) => drop(tx.send(Ok(a))),
        (Job::Append(_, tx), Err(e)) => drop(tx.send(Err(e))),
        (Job::Delete(_, tx), Ok(Done::Count(n))) => drop(tx.send(Ok(n))),
        (Job::Delete(_, tx), Err(e)) => drop(tx.send(Err(e))),
        (Job::DeletePilot(_, tx), Ok(Done::Keys(k))) => drop(tx.send(Ok(k))),
        (Job::DeletePilot(_, tx), Err(e)) => drop(tx.send(Err(e))),
        (Job::CreateRoom(_, tx), Ok(Done::Room(r))) => drop(tx.send(Ok(*r))),
        (Job::CreateRoom(_, tx), Err(e)) => drop(tx.send(Err(e))),
        (Job::AppendRoom(_, tx), Ok(Done::Appended(a))) => drop(tx.send(Ok(a))),
        (Job::AppendRoom(_, tx), Err(e)) => drop(tx.send(Err(e))),
        (Job::Answers(_, _, _, tx) | Job::Finish(_, _, _, tx) | Job::SetMeta(_, _, _, tx) | Job::Import(_, tx), r) => {
            drop(tx.send(r.map(|d| matches!(d, Done::Flag(true)))))
        }
        (_, Ok(_)) => unreachable!("each job kind gives its own result"),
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

    async fn send<T>(&self, make: impl FnOnce(oneshot::Sender<Result<T, StoreError>>) -> Job) -> Result<T, StoreError> {
        let (tx, rx) = oneshot::channel();
        self.0.send(make(tx)).map_err(|_| StoreError::WriterGone)?;
        rx.await.map_err(|_| StoreError::WriterGone)?
    }

    pub(super) async fn create_session(&self, n: NewSession) -> Result<Created, StoreError> {
        self.send(|r| Job::Create(Box::new(n), r)).await
    }

    pub(super) async fn append(&self, a: Append) -> Result<Appended, StoreError> {
        self.send(|r| Job::Append(a, r)).await
    }

    pub(super) async fn save_answers(&self, session: &str, json: String, now_ms: i64) -> Result<bool, StoreError> {
        self.send(|r| Job::Answers(session.to_string(), json, now_ms, r)).await
    }

    pub(super) async fn finish(&self, session: &str, code: &str, now_ms: i64) -> Result<bool, StoreError> {
        self.send(|r| Job::Finish(session.to_string(), code.to_string(), now_ms, r)).await
    }

    pub(super) async fn delete(&self, session: &str) -> Result<Option<u32>, StoreError> {
        self.send(|r| Job::Delete(session.to_string(), r)).await
    }

    pub(super) async fn delete_pilot(&self, study: &str) -> Result<Vec<String>, StoreError> {
        self.send(|r| Job::DeletePilot(study.to_string(), r)).await
    }

    pub(super) async fn set_meta(&self, key: &str, value: &str, replace: bool) -> Result<bool, StoreError> {
        self.send(|r| Job::SetMeta(key.to_string(), value.to_string(), replace, r)).await
    }

    pub(super) async fn create_room(&self, n: NewRoom) -> Result<RoomCreated, StoreError> {
        self.send(|r| Job::CreateRoom(Box::new(n), r)).await
    }

    pub(super) async fn append_room(&self, a: RoomAppend) -> Result<Appended, StoreError> {
        self.send(|r| Job::AppendRoom(a, r)).await
    }

    pub(super) async fn import(&self, row: SessionRow, lines: Vec<String>) -> Result<bool, StoreError> {
        self.send(|r| Job::Import(Box::new((row, lines)), r)).await
    }
}
