//! Running on several threads. With the `parallel` feature the contact stage and the integrator
//! split their loops over rayon's threads; results are bit-identical for any thread count (see
//! the crates' docs for how). Without it everything runs on the calling thread.

/// Why a thread count cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ThreadsError {
    /// Zero threads asked for.
    #[error("the thread count must be at least 1")]
    Zero,
    /// More than one thread without the `parallel` feature.
    #[error("{0} threads asked for, but this build has no `parallel` feature; rebuild with --features parallel")]
    NotBuilt(usize),
    /// rayon could not start the pool.
    #[error("cannot start {threads} threads: {reason}")]
    Pool {
        /// Threads asked for.
        threads: usize,
        /// rayon's message.
        reason: String,
    },
}

/// Runs `f` with `threads` worker threads for the library's parallel loops.
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> Result<T, ThreadsError> {
    if threads == 0 {
        return Err(ThreadsError::Zero);
    }
    #[cfg(feature = "parallel")]
    {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| ThreadsError::Pool {
                threads,
                reason: e.to_string(),
            })?;
        Ok(pool.install(f))
    }
    #[cfg(not(feature = "parallel"))]
    {
        if threads > 1 {
            return Err(ThreadsError::NotBuilt(threads));
        }
        Ok(f())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_counts_are_checked() {
        assert!(matches!(with_threads(0, || ()), Err(ThreadsError::Zero)));
        assert_eq!(with_threads(1, || 7).unwrap(), 7);
        #[cfg(feature = "parallel")]
        assert_eq!(with_threads(2, rayon::current_num_threads).unwrap(), 2);
        #[cfg(not(feature = "parallel"))]
        assert!(matches!(with_threads(2, || ()), Err(ThreadsError::NotBuilt(2))));
    }
}
