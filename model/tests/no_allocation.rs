//! Evaluating a flow model's field and Jacobian allocates nothing, in every dimension up to 8 (stack
//! arrays of `MAX_DIM`): counted by a global allocator, per thread.

use model::flow::ShearFlow;
use model::spline::Knots;
use model::{ContractingNet, MAX_DIM};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct Counting;

// A global allocator is the only way to observe allocations; this one only counts and forwards to System.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|a| a.get())
}

#[test]
fn the_field_and_its_jacobian_allocate_nothing_in_any_dimension() {
    let before = allocations();
    let counted = std::hint::black_box(vec![1u8; 3]);
    assert!(
        allocations() > before && counted.len() == 3,
        "the counter counts"
    );
    for n in 2..=MAX_DIM {
        let flow = ShearFlow::on_default_directions(n, 12, Knots::symmetric(1.3, 8), |_, _, i| {
            0.01 * i as f64
        })
        .unwrap();
        let k = (0..n * n)
            .map(|i| if i % (n + 1) == 0 { 1.0 } else { 0.0 })
            .collect();
        let net = ContractingNet::linear(n, k).unwrap();
        let z = [0.3, -0.2, 0.5, 0.1, -0.7, 0.4, 0.9, -0.1];
        let (mut f, mut df) = ([0.0; MAX_DIM], [0.0; MAX_DIM * MAX_DIM]);
        let before = allocations();
        for _ in 0..100 {
            flow.field(&net, &z[..n], &mut f[..n]);
            flow.field_with_jacobian(&net, &z[..n], &mut f[..n], &mut df[..n * n]);
            let mut y = [0.0; MAX_DIM];
            flow.map(&z[..n], &mut y[..n]);
            flow.unmap(&y[..n], &mut f[..n]);
        }
        assert_eq!(allocations(), before, "{n}-D");
    }
}
