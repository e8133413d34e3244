//! Parallel iteration: rayon's, or with the `rayon` feature off, the same method names on
//! plain sequential iterators, so that every stage is written once. The solver's results
//! do not depend on it: every sum is taken in an order fixed by indices and chunks, never
//! by threads.

#[cfg(feature = "rayon")]
pub(crate) use rayon::prelude::*;

#[cfg(not(feature = "rayon"))]
pub(crate) use serial::*;

#[cfg(not(feature = "rayon"))]
mod serial {
    /// `into_par_iter` on anything iterable: its sequential iterator.
    pub(crate) trait IntoParallelIterator: IntoIterator + Sized {
        fn into_par_iter(self) -> Self::IntoIter {
            self.into_iter()
        }
    }
    impl<I: IntoIterator> IntoParallelIterator for I {}

    /// `par_iter` on a slice: its sequential iterator.
    pub(crate) trait ParallelSlice<T> {
        fn par_iter(&self) -> std::slice::Iter<'_, T>;
    }
    impl<T> ParallelSlice<T> for [T] {
        fn par_iter(&self) -> std::slice::Iter<'_, T> {
            self.iter()
        }
    }

    /// `par_iter_mut` and `par_chunks_mut` on a slice: the sequential ones.
    pub(crate) trait ParallelSliceMut<T> {
        fn par_iter_mut(&mut self) -> std::slice::IterMut<'_, T>;
        fn par_chunks_mut(&mut self, size: usize) -> std::slice::ChunksMut<'_, T>;
    }
    impl<T> ParallelSliceMut<T> for [T] {
        fn par_iter_mut(&mut self) -> std::slice::IterMut<'_, T> {
            self.iter_mut()
        }
        fn par_chunks_mut(&mut self, size: usize) -> std::slice::ChunksMut<'_, T> {
            self.chunks_mut(size)
        }
    }

    /// rayon's tuning and flattening adaptors, on a sequential iterator.
    pub(crate) trait ParallelIterator: Iterator + Sized {
        /// No splitting to tune.
        fn with_min_len(self, _len: usize) -> Self {
            self
        }
        /// No splitting to tune.
        fn with_max_len(self, _len: usize) -> Self {
            self
        }
        /// `flat_map`.
        fn flat_map_iter<U: IntoIterator, F: FnMut(Self::Item) -> U>(
            self,
            f: F,
        ) -> std::iter::FlatMap<Self, U, F> {
            self.flat_map(f)
        }
        /// Collects into `v`, replacing what it held (its allocation is reused).
        fn collect_into_vec(self, v: &mut Vec<Self::Item>) {
            v.clear();
            v.extend(self);
        }
    }
    impl<I: Iterator> ParallelIterator for I {}
}

/// A world's own worker threads (`World::set_threads`).
#[cfg(feature = "rayon")]
pub(crate) type Pool = rayon::ThreadPool;

/// A pool of `threads` worker threads, or why it cannot be started.
#[cfg(feature = "rayon")]
pub(crate) fn build_pool(threads: usize) -> Result<Pool, &'static str> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("carve-dem-{i}"))
        .build()
        .map_err(|_| "a number of threads the system can start")
}

/// Worker threads of the pool the caller runs on.
#[cfg(feature = "rayon")]
pub(crate) fn current_num_threads() -> usize {
    rayon::current_num_threads()
}

/// Without the `rayon` feature every step runs on the calling thread: a "pool" of one.
#[cfg(not(feature = "rayon"))]
#[derive(Debug)]
pub(crate) struct Pool;

#[cfg(not(feature = "rayon"))]
impl Pool {
    pub(crate) fn install<R>(&self, f: impl FnOnce() -> R) -> R {
        f()
    }
    pub(crate) fn current_num_threads(&self) -> usize {
        1
    }
}

/// One thread only, without the `rayon` feature.
#[cfg(not(feature = "rayon"))]
pub(crate) fn build_pool(threads: usize) -> Result<Pool, &'static str> {
    if threads == 1 {
        Ok(Pool)
    } else {
        Err("at most 1 (carve-dem was built without its `rayon` feature)")
    }
}

/// One thread, without the `rayon` feature.
#[cfg(not(feature = "rayon"))]
pub(crate) fn current_num_threads() -> usize {
    1
}
