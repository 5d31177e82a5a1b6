//! Jobs handed to a thread of its own a batch at a time: waking the thread
//! costs the sender a few microseconds (a futex wake and a context switch
//! on a busy core), so not every job. The MCAP log's writer and the rerun
//! recording's thread are fed this way.

use std::sync::mpsc::{SyncSender, sync_channel};

/// The sending side: jobs queued here go to the thread [`Batches::batch`]
/// at a time; at most `queue` batches wait for it before a send waits.
pub struct Batches<J> {
    tx: Option<SyncSender<Vec<J>>>,
    pending: Vec<J>,
    batch: usize,
}

/// The thread is gone (it failed or finished): its own result says why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Gone;

impl<J: Send> Batches<J> {
    /// A channel of batches of `batch` jobs (at least one), `queue` of them
    /// in flight; the receiver goes to the thread.
    #[must_use]
    pub fn channel(batch: usize, queue: usize) -> (Self, std::sync::mpsc::Receiver<Vec<J>>) {
        let batch = batch.max(1);
        let (tx, rx) = sync_channel(queue);
        (
            Self {
                tx: Some(tx),
                pending: Vec::with_capacity(batch),
                batch,
            },
            rx,
        )
    }

    /// The jobs a batch holds.
    #[must_use]
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// Queues `job`, handing the batch over when it is full or `last` (the
    /// job that ends the thread's work).
    ///
    /// # Errors
    /// The thread is gone.
    pub fn push(&mut self, job: J, last: bool) -> Result<(), Gone> {
        self.pending.push(job);
        if !last && self.pending.len() < self.batch {
            return Ok(());
        }
        self.hand_over()
    }

    /// Hands over what is queued (nothing if nothing is).
    ///
    /// # Errors
    /// The thread is gone.
    pub fn hand_over(&mut self) -> Result<(), Gone> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let batch = std::mem::replace(&mut self.pending, Vec::with_capacity(self.batch));
        match &self.tx {
            Some(tx) if tx.send(batch).is_ok() => Ok(()),
            _ => Err(Gone),
        }
    }

    /// Closes the channel: the thread's receive ends once it has taken what
    /// was handed over.
    pub fn close(&mut self) {
        self.tx = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_go_a_batch_at_a_time_the_last_at_once_and_a_gone_thread_is_said() {
        let (mut jobs, rx) = Batches::channel(3, 4);
        assert_eq!(jobs.batch(), 3);
        jobs.push(1, false).unwrap();
        jobs.push(2, false).unwrap();
        assert!(rx.try_recv().is_err(), "two of three: still queued");
        jobs.push(3, false).unwrap();
        assert_eq!(rx.try_recv().unwrap(), vec![1, 2, 3]);
        jobs.push(4, true).unwrap();
        assert_eq!(rx.try_recv().unwrap(), vec![4], "the last job goes at once");
        jobs.push(5, false).unwrap();
        jobs.hand_over().unwrap();
        assert_eq!(rx.try_recv().unwrap(), vec![5]);
        jobs.hand_over().unwrap();
        assert!(
            rx.try_recv().is_err(),
            "nothing queued: nothing handed over"
        );
        drop(rx);
        assert_eq!(jobs.push(6, true), Err(Gone));
        jobs.close();
        assert_eq!(jobs.push(7, true), Err(Gone));
    }
}
