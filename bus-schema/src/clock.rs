//! System-wide monotonic clock used for the `mono_ns` wall stamp.

/// CLOCK_MONOTONIC in nanoseconds.
///
/// CLOCK_MONOTONIC is one clock for every process on the machine, so a stamp written by
/// the publisher can be subtracted from a reading in the subscriber to get a one-way hop
/// latency without any clock synchronisation.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC is always supported on
    // Linux, and on the (impossible) failure path `ts` stays zero instead of being garbage.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    if rc != 0 {
        return 0;
    }
    (ts.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec as u64)
}

#[cfg(test)]
mod tests {
    #[test]
    fn is_monotonic_and_nonzero() {
        let a = super::monotonic_ns();
        let b = super::monotonic_ns();
        assert!(a > 0 && b >= a);
    }
}
