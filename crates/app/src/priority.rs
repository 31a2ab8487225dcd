//! Thread priorities and placement: the threads that must not take the real-time thread's core — the
//! absolute search's pool, the monitor, the simulated world — run at a lower priority
//! (a higher nice value), so that on a two-core vehicle a search in flight slows down
//! instead of delaying a frame's command. Nothing here needs privileges: any thread may
//! lower its own priority.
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
