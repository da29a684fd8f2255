//! The control loop's plant step must not allocate: count allocations around it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn rk4_step_and_derivative_allocate_nothing() {
    for kind in [plant::AeroKind::Ghv, plant::AeroKind::GhvPoly] {
        let p = plant::build_plant(kind, None).unwrap();
        let t = plant::trim::trim(&p, 6.0, 80_000.0, 200_000.0, &Default::default()).unwrap();
        let mut x = t.state;
        let u = [0.5, t.input[1], 1.0, t.input[3]];
        let before = ALLOCS.load(Ordering::SeqCst);
        for _ in 0..1000 {
            let lim = p.apply_limits(&u);
            p.rk4_step(&mut x, &lim.input, 1e-3);
            let _ = p.derivative(&x, &lim.input);
        }
        let after = ALLOCS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "{kind:?}: {} allocations in 1000 steps",
            after - before
        );
        assert!(x.iter().all(|v| v.is_finite()));
    }
}
