//! One cancellation token for a whole run: a user's Ctrl-C, a Python caller or a test sets it,
//! and every part of the work that can take long (the demo's IBS, the optimisers, the recorded
//! IBS jobs, an evaluation's queue) looks at the same token. Clones share one flag.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Set once to stop the work at its next check; never unset.
#[derive(Clone, Debug, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A token nobody has set yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks every holder of this token (or a clone of it) to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether [`Self::cancel`] was called on this token or a clone of it.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clone_sees_the_cancel_of_the_original_and_a_new_token_does_not() {
        let a = Cancel::new();
        let b = a.clone();
        assert!(!b.is_cancelled());
        a.cancel();
        assert!(b.is_cancelled());
        assert!(!Cancel::new().is_cancelled());
    }
}
