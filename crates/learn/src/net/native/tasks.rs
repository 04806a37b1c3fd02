//! Where the native network's work runs: rayon tasks on the pool the caller runs in
//! (`train.threads`, [`crate::backend::native`]), or, inside [`serially`] (the learner at one
//! thread), in order on the calling thread. A pass is split into tasks by its shapes alone,
//! never by the thread count, and only along what is not summed over (images, rows, output
//! channels or columns, elements), so its results are the same bits at any thread count and
//! the same as one pass over the whole.

use rayon::prelude::*;

/// A pass over `rows` images is split into at most this many tasks, which rayon runs on the
/// threads of the pool it runs in (`train.threads`). The tasks depend on the shapes only,
/// never on the thread count, and split only what is not summed over (images, output
/// channels), so results do not depend on the threads either.
pub const TASKS: usize = 16;

/// Images per task of a pass over `rows` images of `floats` floats of work buffers each:
/// [`TASKS`] tasks, of at least [`TASK_FLOATS`] floats each; one task [`serially`].
pub fn task_images(rows: usize, floats: usize) -> usize {
    if SERIAL.get() {
        // One task: the fewest products (each packs its operands), the same bits.
        return rows.max(1);
    }
    rows.div_ceil(TASKS).max(TASK_FLOATS / floats.max(1)).clamp(1, rows.max(1))
}

/// The least work of a task (floats of its buffers): smaller ones cost more to hand to a
/// thread than to compute (acting's few rows run as one task).
pub const TASK_FLOATS: usize = 1 << 13;

/// Runs `f` on every task: in parallel on the current rayon pool, or in order on this thread
/// inside [`serially`] (the learner at one thread, which so hands nothing to another thread).
pub fn run_tasks<T: Send>(tasks: Vec<T>, f: impl Fn(T) + Sync + Send) {
    if SERIAL.get() {
        tasks.into_iter().for_each(f);
    } else {
        tasks.into_par_iter().for_each(f);
    }
}

/// `(a(), b())`: at the same time on the current rayon pool (each may hand its passes' tasks
/// to the other's thread), or `a` then `b` on this thread inside [`serially`]. For work whose
/// results do not depend on each other's, so the order changes no bit.
pub fn both<A: Send, B: Send>(a: impl FnOnce() -> A + Send, b: impl FnOnce() -> B + Send) -> (A, B) {
    if SERIAL.get() {
        let a = a();
        (a, b())
    } else {
        rayon::join(a, b)
    }
}

/// Runs `f` with every pass it makes on this thread, task by task in order (the same results
/// as in parallel). The thread's mode before is restored however `f` ends, a panic included.
pub fn serially<R>(f: impl FnOnce() -> R) -> R {
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            SERIAL.set(self.0);
        }
    }
    let _restore = Restore(SERIAL.replace(true));
    f()
}

/// Whether this thread runs its passes' tasks itself, in order ([`serially`]).
pub fn is_serial() -> bool {
    SERIAL.get()
}

thread_local! {
    /// Whether this thread runs its passes' tasks itself, in order ([`serially`]).
    static SERIAL: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}
