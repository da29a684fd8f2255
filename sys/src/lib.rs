//! The one place the GHV runtime talks to the operating system: the monotonic clock,
//! absolute-deadline sleeps, `poll(2)`, CPU placement, real-time scheduling, signals and
//! process resources, and read-only file mappings. Everything else in the workspace is safe Rust on top of these calls.
//!
//! Built on `rustix` and `signal-hook`; `libc` remains only for `sched_setscheduler(2)`,
//! `getrusage(2)` and the `SIGPIPE` disposition, which rustix does not wrap.

use std::os::fd::BorrowedFd;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use rustix::thread::ClockId;

/// CLOCK_MONOTONIC in nanoseconds.
///
/// CLOCK_MONOTONIC is one clock for every process on the machine, so a stamp written by a
/// publisher can be subtracted from a reading in a subscriber to get a one-way latency
/// without any clock synchronisation.
pub fn monotonic_ns() -> u64 {
    let ts = rustix::time::clock_gettime(ClockId::Monotonic);
    (ts.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec as u64)
}

/// Wall-clock time (CLOCK_REALTIME) in nanoseconds since the Unix epoch.
pub fn realtime_ns() -> u64 {
    let ts = rustix::time::clock_gettime(ClockId::Realtime);
    (ts.tv_sec.max(0) as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec as u64)
}

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns` (absolute, so errors never
/// accumulate); a signal does not cut the sleep short, the caller checks its stop flag.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = rustix::time::Timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as _,
        tv_nsec: (deadline_ns % 1_000_000_000) as _,
    };
    while let Err(rustix::io::Errno::INTR) =
        rustix::thread::clock_nanosleep_absolute(ClockId::Monotonic, &ts)
    {}
}

/// Waits until `fd` is readable or `timeout` has passed; true when readable. EINTR counts
/// as a timeout-free early return (false): callers decide by their own clock.
pub fn wait_readable(fd: BorrowedFd<'_>, timeout: Duration) -> std::io::Result<bool> {
    use rustix::event::{PollFd, PollFlags};
    let mut fds = [PollFd::new(&fd, PollFlags::IN)];
    let ts = rustix::time::Timespec {
        tv_sec: timeout.as_secs().min(i64::MAX as u64) as _,
        tv_nsec: timeout.subsec_nanos() as _,
    };
    match rustix::event::poll(&mut fds, Some(&ts)) {
        Ok(n) => Ok(n > 0),
        Err(rustix::io::Errno::INTR) => Ok(false),
        Err(e) => Err(e.into()),
    }
}

/// Caps the kernel's send buffer of socket `fd` at `bytes` (Linux doubles it, and turns
/// its autotuning, up to 4 MiB, off): what a slow peer can leave queued stays small.
pub fn set_send_buffer(fd: BorrowedFd<'_>, bytes: usize) -> std::io::Result<()> {
    rustix::net::sockopt::set_socket_send_buffer_size(fd, bytes).map_err(Into::into)
}

/// Sets this thread's timer slack to 1 ns (default 50 us), so absolute-deadline sleeps wake
/// on time rather than being batched with other timers.
pub fn set_min_timer_slack() {
    // A refusal only costs wake-up precision; nothing to report.
    let _ = rustix::thread::set_current_timer_slack(std::num::NonZeroU64::new(1));
}

/// CPUs this process may run on (its affinity mask), in increasing order.
pub fn allowed_cpus() -> std::io::Result<Vec<usize>> {
    let set = rustix::thread::sched_getaffinity(None)?;
    Ok((0..rustix::thread::CpuSet::MAX_CPU)
        .filter(|&c| set.is_set(c))
        .collect())
}

/// Restricts this process to `cpu`.
pub fn pin_to_cpu(cpu: usize) -> std::io::Result<()> {
    if cpu >= rustix::thread::CpuSet::MAX_CPU {
        return Err(std::io::Error::from(std::io::ErrorKind::InvalidInput));
    }
    let mut set = rustix::thread::CpuSet::new();
    set.set(cpu);
    rustix::thread::sched_setaffinity(None, &set)?;
    Ok(())
}

/// Switches this thread to SCHED_FIFO at `priority` (1..=99).
pub fn set_fifo_priority(priority: i32) -> std::io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: `param` is a valid sched_param for the duration of the call; pid 0 is this
    // thread.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

/// User + system CPU time of this process, s (NaN if the kernel refuses).
pub fn cpu_seconds() -> f64 {
    // SAFETY: rusage is plain data; getrusage only writes into the struct we pass.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return f64::NAN;
    }
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

/// Resident set size of process `pid` in bytes (from `/proc/PID/status`), `None` when the
/// process is gone.
pub fn rss_bytes(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = text.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Signals the runtime sends to its children.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sig {
    /// Asks a node to stop at its next check (the launcher's first request).
    Interrupt,
    /// Asks a process to stop (what a dead launcher's children receive).
    Terminate,
    /// Ends a process that did not stop.
    Kill,
    /// Freezes a process (a stall, for fault injection).
    Stop,
    /// Resumes a frozen process.
    Continue,
}

impl Sig {
    fn rustix(self) -> rustix::process::Signal {
        match self {
            Sig::Interrupt => rustix::process::Signal::INT,
            Sig::Terminate => rustix::process::Signal::TERM,
            Sig::Kill => rustix::process::Signal::KILL,
            Sig::Stop => rustix::process::Signal::STOP,
            Sig::Continue => rustix::process::Signal::CONT,
        }
    }
}

/// Sends `sig` to process `pid`. The caller must know `pid` is its own unreaped child (or
/// otherwise cannot have been reused); an error means the process is already gone.
pub fn send_signal(pid: u32, sig: Sig) -> std::io::Result<()> {
    let pid = i32::try_from(pid)
        .ok()
        .and_then(rustix::process::Pid::from_raw)
        .ok_or_else(|| std::io::Error::from(std::io::ErrorKind::InvalidInput))?;
    rustix::process::kill_process(pid, sig.rustix())?;
    Ok(())
}

/// Signals every process of the process group `pgid` (a child started in its own group,
/// and whatever it started: a wrapper such as `sh -c`, `uv run` and the real program).
pub fn send_group_signal(pgid: u32, sig: Sig) -> std::io::Result<()> {
    let pid = i32::try_from(pgid)
        .ok()
        .and_then(rustix::process::Pid::from_raw)
        .ok_or_else(|| std::io::Error::from(std::io::ErrorKind::InvalidInput))?;
    rustix::process::kill_process_group(pid, sig.rustix())?;
    Ok(())
}

/// Whether the process group `pgid` still has a member.
pub fn group_alive(pgid: u32) -> bool {
    i32::try_from(pgid)
        .ok()
        .and_then(rustix::process::Pid::from_raw)
        .is_some_and(|p| rustix::process::test_kill_process_group(p).is_ok())
}

/// What a child of the launcher does between fork and exec: SIGTERM when the launcher
/// dies ([`terminate_with_parent`]), and every inherited descriptor above stderr marked
/// close-on-exec, so the launcher's bus and node-monitor descriptors do not leak into a
/// program it starts. Async-signal-safe (two system calls, no allocation, no lock).
pub fn launcher_child_setup() -> std::io::Result<()> {
    terminate_with_parent()?;
    // close_range(3, ~0, CLOSE_RANGE_CLOEXEC): marks instead of closing, so the pipe the
    // standard library reports a failed exec on keeps working. Linux 5.11 and later; an
    // older kernel leaves the descriptors as they were.
    const CLOSE_RANGE_CLOEXEC: libc::c_uint = 1 << 2;
    // SAFETY: a raw system call with plain integer arguments; it touches no memory.
    let _ = unsafe { libc::syscall(libc::SYS_close_range, 3u32, u32::MAX, CLOSE_RANGE_CLOEXEC) };
    Ok(())
}

/// Asks the kernel to send this process SIGTERM when its parent dies, so a process whose
/// launcher was killed stops cleanly (finalizes its log, writes its history) instead of
/// running on unsupervised. Async-signal-safe (one system call): the launcher calls it in
/// each child between fork and exec, where it survives the exec.
pub fn terminate_with_parent() -> std::io::Result<()> {
    rustix::process::set_parent_process_death_signal(Some(rustix::process::Signal::TERM))?;
    Ok(())
}

/// The process group of `pid` (`None` when the process is gone).
pub fn process_group_of(pid: u32) -> Option<u32> {
    let p = i32::try_from(pid)
        .ok()
        .and_then(rustix::process::Pid::from_raw)?;
    rustix::process::getpgid(Some(p))
        .ok()
        .map(|g| g.as_raw_nonzero().get() as u32)
}

/// The parent process id (0 when there is none).
pub fn parent_pid() -> u32 {
    rustix::process::getppid().map_or(0, |p| p.as_raw_nonzero().get() as u32)
}

/// Restores the default SIGPIPE disposition (terminate quietly), for command-line tools
/// whose output may go into `head`: Rust ignores SIGPIPE, which turns a closed pipe into
/// a panic in `println!`.
pub fn default_sigpipe() {
    // SAFETY: setting a signal's disposition to SIG_DFL installs no handler code.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Writes one line to stderr and ignores a failure: a process whose stderr is gone (its
/// launcher died) must not panic on its next log line.
pub fn eprint_line(line: &str) {
    use std::io::Write as _;
    let mut e = std::io::stderr().lock();
    let _ = e.write_all(line.as_bytes());
    let _ = e.write_all(b"\n");
}

/// Standard error that never fails: what cannot be written (the launcher that reads it is
/// gone) is dropped. The writer of the nodes' log lines, so a logger's own error path
/// (which reports a failed write with `eprintln!`, a panic on a closed pipe) never runs.
#[derive(Debug, Clone, Copy, Default)]
pub struct QuietStderr;

impl std::io::Write for QuietStderr {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let _ = std::io::stderr().write_all(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let _ = std::io::stderr().flush();
        Ok(())
    }
}

static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The process-wide stop flag, set by SIGINT or SIGTERM once [`install_stop_signals`] ran.
pub fn stop_flag() -> &'static Arc<AtomicBool> {
    STOP.get_or_init(|| Arc::new(AtomicBool::new(false)))
}

/// Makes SIGINT and SIGTERM set [`stop_flag`] (and nothing else), so every loop can finish
/// its iteration, write its outputs and exit.
pub fn install_stop_signals() -> std::io::Result<()> {
    let flag = stop_flag();
    signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(flag))?;
    signal_hook::flag::register(signal_hook::consts::SIGTERM, Arc::clone(flag))?;
    Ok(())
}

/// True once SIGINT/SIGTERM arrived (or [`request_stop`] was called).
pub fn stop_requested() -> bool {
    stop_flag().load(Ordering::Relaxed)
}

/// Sets the stop flag from inside the process (e.g. the parent is gone).
pub fn request_stop() {
    stop_flag().store(true, Ordering::SeqCst);
}

/// A regular file mapped read-only into memory, for reading a log of any length in one
/// pass: the reader hands back the pages it has passed ([`MappedFile::release`]), so only
/// a bounded part of the file is ever resident. Reading released pages again is still
/// correct (the kernel refetches them from the file).
pub struct MappedFile {
    ptr: *mut std::ffi::c_void,
    len: usize,
    released: std::sync::atomic::AtomicUsize,
}

// SAFETY: the mapping is read-only and private; nothing writes through it.
unsafe impl Send for MappedFile {}
// SAFETY: as above; `release` only drops pages, which later reads fault back in.
unsafe impl Sync for MappedFile {}

/// How much a reader passes before it hands pages back, bytes.
const RELEASE_STEP_BYTES: usize = 16 << 20;

impl MappedFile {
    /// Maps the first `len` bytes of `file` (`len` > 0, at most the file's length).
    pub fn map(file: &std::fs::File, len: usize) -> std::io::Result<Self> {
        use rustix::mm::{mmap, MapFlags, ProtFlags};
        if len == 0 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "an empty file cannot be mapped",
            ));
        }
        // SAFETY: a fresh private read-only mapping chosen by the kernel; the file stays
        // open for the call and the mapping keeps its own reference.
        let ptr = unsafe {
            mmap(
                std::ptr::null_mut(),
                len,
                ProtFlags::READ,
                MapFlags::PRIVATE,
                file,
                0,
            )
        }?;
        Ok(Self {
            ptr,
            len,
            released: std::sync::atomic::AtomicUsize::new(0),
        })
    }

    /// The mapped bytes.
    pub fn bytes(&self) -> &[u8] {
        // SAFETY: `ptr` maps `len` readable bytes for the lifetime of `self`.
        unsafe { std::slice::from_raw_parts(self.ptr as *const u8, self.len) }
    }

    /// Hands back the resident pages before byte `upto` once the reader has passed
    /// another 16 MiB (a hint: reading them again is correct, only slower).
    pub fn release(&self, upto: usize) {
        let page = rustix::param::page_size();
        let upto = upto.min(self.len) / page * page;
        let done = self.released.load(Ordering::Relaxed);
        if upto < done + RELEASE_STEP_BYTES {
            return;
        }
        // SAFETY: the range lies inside the mapping, page-aligned; DONTNEED on a private,
        // never-written file mapping only drops pages, which later reads refetch.
        let r = unsafe {
            rustix::mm::madvise(
                (self.ptr as *mut u8).add(done) as *mut std::ffi::c_void,
                upto - done,
                rustix::mm::Advice::LinuxDontNeed,
            )
        };
        if r.is_ok() {
            self.released.store(upto, Ordering::Relaxed);
        }
    }
}

impl Drop for MappedFile {
    fn drop(&mut self) {
        // SAFETY: unmaps exactly the mapping `map` made; no slice of it outlives `self`.
        let _ = unsafe { rustix::mm::munmap(self.ptr, self.len) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_clock_advances_and_sleeps_reach_their_deadline() {
        let t0 = monotonic_ns();
        assert!(t0 > 0);
        sleep_until_ns(t0 + 2_000_000);
        assert!(monotonic_ns() >= t0 + 2_000_000);
        assert!(realtime_ns() > 1_600_000_000_000_000_000);
    }

    #[test]
    fn affinity_lists_and_pins_an_allowed_cpu() {
        let cpus = allowed_cpus().unwrap();
        assert!(!cpus.is_empty());
        pin_to_cpu(cpus[0]).unwrap();
        assert_eq!(allowed_cpus().unwrap(), vec![cpus[0]]);
        assert!(pin_to_cpu(usize::MAX).is_err());
    }

    #[test]
    fn resources_of_this_process_are_readable() {
        assert!(cpu_seconds() >= 0.0);
        assert!(rss_bytes(std::process::id()).unwrap() > 1 << 20);
        assert!(rss_bytes(u32::MAX).is_none());
    }

    #[test]
    fn a_stop_signal_sets_the_flag() {
        install_stop_signals().unwrap();
        send_signal(std::process::id(), Sig::Terminate).unwrap();
        let end = monotonic_ns() + 1_000_000_000;
        while !stop_requested() && monotonic_ns() < end {
            std::thread::yield_now();
        }
        assert!(stop_requested());
    }
}
