//! The traversal stack: a fixed array that is not initialised before use. A zeroed
//! `[(u32, f32); 96]` cost a 768-byte `memset` per ray (about 5 % of the instructions of an
//! incoherent closest-hit query); this one writes only the entries it pushes.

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
