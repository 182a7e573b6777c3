//! The traversal stack: a fixed array that is not initialised before use. A zeroed
//! `[(u32, f32); 96]` cost a 768-byte `memset` per ray (about 5 % of the instructions of an
//! incoherent closest-hit query); this one writes only the entries it pushes.
//!
//! Also the prefetch hint that traversal gives for the nodes and leaves it will visit next.

use std::mem::MaybeUninit;

/// A LIFO of at most `N` copies of `T` (pushing more panics, as an out-of-bounds index).
pub struct Stack<T: Copy, const N: usize> {
    items: [MaybeUninit<T>; N],
    len: usize,
}

impl<T: Copy, const N: usize> Stack<T, N> {
    /// An empty stack.
    #[inline(always)]
    pub fn new() -> Self {
        Stack {
            items: [const { MaybeUninit::uninit() }; N],
            len: 0,
        }
    }

    /// Pushes `v`.
    #[inline(always)]
    pub fn push(&mut self, v: T) {
        self.items[self.len] = MaybeUninit::new(v);
        self.len += 1;
    }

    /// Pops the last pushed value.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub fn pop(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: entries below `len` were written by `push` and never moved out (T: Copy).
        Some(unsafe { self.items[self.len].assume_init() })
    }
}

/// Asks the processor to bring the cache lines of `*p` into L1 ahead of their use (a hint:
/// it never faults, whatever the address). Traversal issues it for the nodes it pushes, whose
/// fetch would otherwise wait until they are popped: on a tree larger than the caches each
/// node visited is a dependent miss.
#[inline(always)]
#[allow(unsafe_code)]
pub fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = p.cast::<i8>();
        let mut off = 0;
        while off < std::mem::size_of::<T>() {
            // SAFETY: a prefetch reads nothing architecturally and cannot fault; the
            // address is only computed (`wrapping_add`), never dereferenced.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(off)) };
            off += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn last_in_first_out() {
        let mut s: Stack<(u32, f32), 4> = Stack::new();
        assert_eq!(s.pop(), None);
        s.push((1, 1.0));
        s.push((2, 2.0));
        assert_eq!(s.pop(), Some((2, 2.0)));
        s.push((3, 3.0));
        assert_eq!(s.pop(), Some((3, 3.0)));
        assert_eq!(s.pop(), Some((1, 1.0)));
        assert_eq!(s.pop(), None);
    }

    #[test]
    #[should_panic]
    fn overflow_panics() {
        let mut s: Stack<u32, 2> = Stack::new();
        for i in 0..3 {
            s.push(i);
        }
    }
}
