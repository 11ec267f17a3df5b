//! What `run --realtime` may ask of the operating system for its loop: a CPU of its own
//! (`--pin-cpu`, `sched_setaffinity`), the real-time FIFO scheduler (`--fifo`,
//! `sched_setscheduler` with `SCHED_FIFO`) and memory that is never paged out (`--mlock`,
//! `mlockall`). Pinning and FIFO apply to the thread that runs the loop (threads it spawns
//! later inherit them, which is why `run` refuses them for an MPPI with worker threads);
//! `mlockall` locks the whole process.
//!
//! A request the OS refuses is not an error: the run goes on without it and the note says what
//! was refused and what would grant it (`SCHED_FIFO` needs the `CAP_SYS_NICE` capability or an
//! `RLIMIT_RTPRIO` of at least the priority, `ulimit -r`; `mlockall` needs `CAP_IPC_LOCK` or a
//! large enough `ulimit -l`). A request that cannot be right on any machine (a CPU the machine
//! does not have, a priority outside 1-99) is refused before the run, by [`RealtimeRequest::check`].
//! `libc` makes the calls: no maintained crate covers all three.

/// What the loop asks for.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RealtimeRequest {
    /// Pin the loop's thread to this CPU.
    pub cpu: Option<usize>,
    /// Run it under `SCHED_FIFO` at this priority (1-99).
    pub fifo: Option<i32>,
    /// Lock the process's memory (current and future) in RAM.
    pub lock_memory: bool,
}

impl RealtimeRequest {
    /// Whether anything is asked.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Refuses what no machine could grant.
    ///
    /// # Errors
    /// A message naming the flag.
    pub fn check(&self) -> Result<(), String> {
        let cpus = std::thread::available_parallelism().map_or(1, usize::from);
        if let Some(cpu) = self.cpu
            && cpu >= cpus
        {
            return Err(format!(
                "--pin-cpu {cpu}: this machine has CPUs 0 to {} only",
                cpus - 1
            ));
        }
        if let Some(p) = self.fifo
            && !(1..=99).contains(&p)
        {
            return Err(format!(
                "--fifo {p}: a SCHED_FIFO priority is 1 (lowest) to 99"
            ));
        }
        Ok(())
    }

    /// Applies the request to the calling thread: one note per item, granted or not.
    pub fn apply(&self) -> Applied {
        let mut notes = Vec::new();
        let mut fifo = false;
        if let Some(cpu) = self.cpu {
            // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET writes inside it.
            let rc = unsafe {
                let mut set: libc::cpu_set_t = std::mem::zeroed();
                libc::CPU_SET(cpu, &mut set);
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
            };
            notes.push(if rc == 0 {
                format!("pinned to CPU {cpu}")
            } else {
                format!(
                    "not pinned to CPU {cpu}: {} (the run goes on unpinned)",
                    std::io::Error::last_os_error()
                )
            });
        }
        if let Some(priority) = self.fifo {
            let param = libc::sched_param {
                sched_priority: priority,
            };
            // SAFETY: a valid sched_param for the calling thread (pid 0).
            let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
            fifo = rc == 0;
            notes.push(if rc == 0 {
                format!("SCHED_FIFO at priority {priority}")
            } else {
                format!(
                    "SCHED_FIFO {priority} refused: {} (it needs CAP_SYS_NICE, e.g. root, or \
                     `ulimit -r {priority}`); the run goes on at normal priority",
                    std::io::Error::last_os_error()
                )
            });
        }
        if self.lock_memory {
            // SAFETY: no pointers; flags from libc.
            let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
            notes.push(if rc == 0 {
                "memory locked (mlockall)".to_string()
            } else {
                format!(
                    "mlockall refused: {} (it needs CAP_IPC_LOCK or a larger `ulimit -l`); \
                     pages may still be swapped out",
                    std::io::Error::last_os_error()
                )
            });
        }
        Applied { notes, fifo }
    }
}

/// What [`RealtimeRequest::apply`] got.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Applied {
    /// One line per item asked: granted, or refused and why.
    pub notes: Vec<String>,
    /// Whether the loop now runs under `SCHED_FIFO`.
    pub fifo: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impossible_requests_are_refused_and_pinning_to_cpu_0_is_granted() {
        let e = RealtimeRequest {
            cpu: Some(100_000),
            ..Default::default()
        }
        .check()
        .unwrap_err();
        assert!(e.contains("--pin-cpu 100000"), "{e}");
        let e = RealtimeRequest {
            fifo: Some(0),
            ..Default::default()
        }
        .check()
        .unwrap_err();
        assert!(e.contains("1 (lowest) to 99"), "{e}");
        assert!(RealtimeRequest::default().is_empty());
        // Pinning a thread of its own to CPU 0 is allowed everywhere (CPU 0 always exists),
        // and leaves the test's other threads alone.
        let notes = std::thread::spawn(|| {
            RealtimeRequest {
                cpu: Some(0),
                ..Default::default()
            }
            .apply()
        })
        .join()
        .unwrap();
        assert_eq!(notes.notes, ["pinned to CPU 0"]);
        assert!(!notes.fifo);
    }
}
