//! The group-commit loop both backends' writers run: take every job
//! waiting (up to [`MAX_GROUP`]) into one transaction; if one of them fails,
//! run each on its own so that the others still commit; answer each job
//! only after the transaction holding it ended. What a transaction is and
//! how a group runs inside it is the backend's ([`GroupWriter`]).

use tokio::sync::mpsc;

use crate::error::StoreError;
use crate::jobs::Job;

/// The most jobs one transaction takes.
pub(crate) const MAX_GROUP: usize = 1024;

/// How a group ended (without the commit's own failure, which is an `Err`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Grouped {
    /// Every job ran and the transaction committed; each job's answer is set.
    Committed,
    /// Some job failed, and the transaction was rolled back.
    RolledBack,
}

/// A backend's writer, as the driver uses it.
pub(crate) trait GroupWriter {
    /// Make ready to write (connect, if the connection is gone). A failure
    /// answers every job of the group with it.
    async fn ready(&mut self) -> Result<(), StoreError> {
        Ok(())
    }

    /// After `ready` failed and its group was answered: wait before the next
    /// group tries again.
    async fn back_off(&mut self) {}

    /// Run `jobs` in one transaction, setting each one's answer.
    async fn group(&mut self, jobs: &mut [Job]) -> Result<Grouped, StoreError>;

    /// Run `job` in a transaction of its own, setting its answer.
    async fn one(&mut self, job: &mut Job) -> Result<(), StoreError>;

    /// What each job of a group is told when `ready` or the commit failed
    /// with `e` (nothing of the group is acknowledged).
    fn failed(&self, e: &StoreError) -> StoreError;

    /// After a group that deleted participant data.
    async fn after_deletes(&mut self) {}
}

/// The jobs waiting after `first`, up to [`MAX_GROUP`] in all.
fn take_group(first: Job, rx: &mut mpsc::UnboundedReceiver<Job>) -> Vec<Job> {
    let mut jobs = vec![first];
    while jobs.len() < MAX_GROUP {
        match rx.try_recv() {
            Ok(j) => jobs.push(j),
            Err(_) => break,
        }
    }
    jobs
}

/// Drain `rx` into `w` until every sender is gone.
pub(crate) async fn drive(mut w: impl GroupWriter, mut rx: mpsc::UnboundedReceiver<Job>) {
    while let Some(first) = rx.recv().await {
        let mut jobs = take_group(first, &mut rx);
        if let Err(e) = w.ready().await {
            // Nothing was written: every request is answered with the
            // failure (the client retries), and the next group tries again.
            for j in jobs {
                j.answer(Err(w.failed(&e)));
            }
            w.back_off().await;
            continue;
        }
        let deletes = jobs.iter().any(Job::deletes);
        match w.group(&mut jobs).await {
            Ok(Grouped::Committed) => {
                for j in jobs {
                    j.answer(Ok(()));
                }
            }
            Ok(Grouped::RolledBack) => {
                for mut j in jobs {
                    let r = w.one(&mut j).await;
                    j.answer(r);
                }
            }
            Err(e) => {
                for j in jobs {
                    j.answer(Err(w.failed(&e)));
                }
            }
        }
        if deletes {
            w.after_deletes().await;
        }
    }
}
