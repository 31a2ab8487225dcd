//! Thread priorities and placement: the threads that must not take the real-time thread's core — the
//! absolute search's pool, the monitor, the simulated world — run at a lower priority
//! (a higher nice value), so that on a two-core vehicle a search in flight slows down
//! instead of delaying a frame's command. That needs no privileges: any thread may lower
//! its own priority. On the vehicle, `run` puts the real-time thread under
//! `SCHED_FIFO` and locks the memory, where it may ([`Priority`]).
#![allow(unsafe_code)]

/// Nice value of the absolute search's threads.
pub const SEARCH_NICE: i32 = 10;

/// Nice value of the monitor and the simulated world.
pub const BACKGROUND_NICE: i32 = 5;

/// Sets the calling thread's nice value (Linux: each thread has its own); returns whether
/// it took. Elsewhere it does nothing.
pub fn lower_current_thread(nice: i32) -> bool {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: setpriority reads no memory of ours; with PRIO_PROCESS and `who` 0 it
        // changes only the calling thread's nice value, and reports failure by its result.
        unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, nice) == 0 }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = nice;
        false
    }
}

/// Ignores SIGHUP for the whole process: a vehicle's session goes on when the terminal
/// it was started from goes away (its lines on standard output are then dropped).
pub fn ignore_hangup() {
    #[cfg(unix)]
    // SAFETY: SIG_IGN as the handler runs no code of ours; signal() only swaps the
    // disposition, and its result (the old handler) is not needed.
    unsafe {
        libc::signal(libc::SIGHUP, libc::SIG_IGN);
    }
}

/// Keeps the calling thread on CPU `cpu`; returns whether it took. Elsewhere it does
/// nothing.
pub fn pin_current_thread(cpu: usize) -> bool {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: the set is a plain bit mask, zeroed and then filled through the libc
        // macros before being passed by pointer with its exact size; sched_setaffinity
        // only reads it and applies to the calling thread (`pid` 0).
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = cpu;
        false
    }
}

/// How the real-time thread is scheduled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Priority {
    /// As every other thread (the simulator, replay, and a vehicle that may not ask).
    #[default]
    Normal,
    /// Linux's `SCHED_FIFO` at this priority (1–99): it runs whenever it is ready, before
    /// every thread of normal priority — the search, the logger, the world.
    Fifo(u8),
}

/// Puts the calling thread under `SCHED_FIFO` at `priority`. Threads it starts afterwards
/// inherit it: call it once the thread has started the ones that must stay below.
pub fn make_current_thread_fifo(priority: u8) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        let param = libc::sched_param {
            sched_priority: i32::from(priority),
        };
        // SAFETY: `param` is a plain struct that lives across the call, which only reads
        // it; pthread_self() is always a valid handle of the calling thread.
        let err =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        match err {
            0 => Ok(()),
            e => Err(std::io::Error::from_raw_os_error(e)),
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = priority;
        Err(std::io::Error::other("SCHED_FIFO is Linux only"))
    }
}

/// The calling thread's scheduling policy is `SCHED_FIFO`.
pub fn current_thread_is_fifo() -> bool {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: sched_getscheduler reads no memory of ours; pid 0 is the calling thread.
        unsafe { libc::sched_getscheduler(0) == libc::SCHED_FIFO }
    }
    #[cfg(not(target_os = "linux"))]
    false
}

/// Locks the process's memory, now and to come, into RAM: no page of the real-time path
/// is ever paged out and faulted back in mid-frame.
pub fn lock_memory() -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: mlockall takes flags only and reports failure by its result.
        let ok = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0;
        if ok {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    }
    #[cfg(not(target_os = "linux"))]
    Err(std::io::Error::other("mlockall is Linux only"))
}

/// Whether this process may put a thread under `SCHED_FIFO` at `priority`: tried on a
/// thread of its own, which then ends (so no other thread inherits it).
pub fn may_use_fifo(priority: u8) -> std::io::Result<()> {
    std::thread::Builder::new()
        .name("fifo-probe".into())
        .spawn(move || make_current_thread_fifo(priority))?
        .join()
        .unwrap_or_else(|_| Err(std::io::Error::other("the probe thread panicked")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifo_takes_where_allowed_and_says_why_where_not() {
        let outcome = std::thread::spawn(|| {
            let result = make_current_thread_fifo(1);
            (
                result.as_ref().map_err(|e| e.kind()).copied(),
                current_thread_is_fifo(),
            )
        })
        .join()
        .unwrap_or((Err(std::io::ErrorKind::Other), false));
        match outcome {
            (Ok(()), fifo) => assert!(fifo, "set but not in effect"),
            (Err(kind), fifo) => {
                assert!(!fifo);
                assert_eq!(kind, std::io::ErrorKind::PermissionDenied);
            }
        }
        // The thread that asked is gone; this one was never changed.
        assert!(!current_thread_is_fifo());
    }
}
