//! The recorder's writer holds no per-chunk state: the heap it uses is the same after
//! 200 chunks and after 20,000 (a flight of 5.5 simulated hours at one chunk a second).
//! Counted with a global allocator, so this file holds one test only.

use recorder::mcap_out::McapOut;
use std::alloc::{GlobalAlloc, Layout, System};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicI64, Ordering};

struct Counting;
static LIVE_BYTES: AtomicI64 = AtomicI64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        LIVE_BYTES.fetch_add(l.size() as i64, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE_BYTES.fetch_sub(l.size() as i64, Ordering::Relaxed);
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LIVE_BYTES.fetch_add(new as i64 - l.size() as i64, Ordering::Relaxed);
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn heap_use_does_not_grow_with_the_number_of_chunks() {
    let d = std::env::temp_dir().join(format!("ghv-mcap-out-mem-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join("long.mcap");
    let mut w = McapOut::create(&p, "test", 1 << 20).unwrap();
    let sid = w.add_schema("a.A", "protobuf", b"schema").unwrap();
    let ids: Vec<u16> = (0..16)
        .map(|i| {
            w.add_channel(sid, &format!("/t{i}"), "protobuf", &BTreeMap::new())
                .unwrap()
        })
        .collect();
    let payload = [7u8; 120];
    let mut t = 0u64;
    // One chunk per simulated second: 100 ticks of every channel, then a flush.
    let mut second = |w: &mut McapOut| {
        for _ in 0..100 {
            t += 10_000_000;
            for &c in &ids {
                w.write(c, 0, t, t, &payload).unwrap();
            }
        }
        w.flush().unwrap();
    };
    for _ in 0..200 {
        second(&mut w);
    }
    let after_200 = LIVE_BYTES.load(Ordering::Relaxed);
    for _ in 0..20_000 {
        second(&mut w);
    }
    let after_20200 = LIVE_BYTES.load(Ordering::Relaxed);
    w.finish().unwrap();
    let _ = std::fs::remove_dir_all(&d);
    assert!(
        after_20200 - after_200 <= 4096,
        "heap grew {} bytes over 20,000 chunks",
        after_20200 - after_200
    );
}
