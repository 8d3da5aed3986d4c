//! Spinning waits, for the short waits of a step's parallel parts: a thread that sleeps
//! costs far more to wake than these waits last (see the `awake` module).

/// The rounds of one spinning wait: each round pauses the core briefly
/// ([`std::hint::spin_loop`]), and every 256th gives it to any other runnable thread
/// (another program's, another pool's) and comes straight back.
#[derive(Debug, Default)]
pub struct BusyWait {
    rounds: u32,
}

impl BusyWait {
    /// Rounds between two yields of the core to the system.
    const YIELD_EVERY: u32 = 256;

    /// One round of the wait.
    #[inline]
    pub fn round(&mut self) {
        self.rounds = self.rounds.wrapping_add(1);
        if self.rounds.is_multiple_of(Self::YIELD_EVERY) {
            std::thread::yield_now();
        } else {
            std::hint::spin_loop();
        }
    }
}
