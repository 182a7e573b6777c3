//! Allocations whose size comes from the input (film resolution, photon counts, subdivision
//! levels): checked against what the machine has before they are made, so that a scene that
//! asks for too much gets a message naming what needs the memory, not an abort.
//!
//! Linux over-commits: a huge `Vec` can be reserved and then kill the process when it is
//! touched. So a request is compared with the machine's physical memory first (an explicit
//! budget), and only then reserved with `try_reserve_exact`.

/// Makes the C allocator give large blocks back to the system when they are freed.
///
/// glibc's `malloc` serves blocks of 128 KiB and more with `mmap`, but each time such a block
/// is freed it raises that threshold to the block's size (up to 32 MiB), so that later large
/// buffers (the film's sums, a BVH build's temporaries, the images that are encoded) come from
/// the heap, where freeing them rarely lowers the resident size. Fixing the threshold at its
/// default keeps the dynamic rule off: on killeroo-simple with the path tracer the peak
/// resident size falls from 36 to 29 MiB; the extra page faults cost well under 1 % of a render.
/// Called once by the binary at start (the Python module leaves its host's allocator alone).
#[allow(unsafe_code)]
pub fn return_large_blocks_to_the_system() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` only sets a tuning parameter of glibc's allocator; it is called before
    // any thread is started, and M_MMAP_THRESHOLD with 128 KiB is within its documented range.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 128 * 1024);
    }
}

/// Arrays at least this large are put on huge pages ([`with_capacity_on_huge_pages`]).
const HUGE_PAGE_MIN_BYTES: usize = 4 << 20;

/// An empty vector with room for `n` items whose memory the kernel is asked to back with
/// huge (2 MiB) pages when it is first touched, for the arrays that the render reads at
/// random over and over (the BVH's nodes and triangle packets).
///
/// With 4 KiB pages a random read of an array of tens of MiB misses the TLB almost every
/// time (this processor's second-level TLB reaches 8 MiB), and each miss walks the page
/// table; Embree asks for the same for its BVH. Linux's default transparent huge pages
/// setting, `madvise`, gives them only to ranges that ask (`MADV_HUGEPAGE`). Only whole
/// 2 MiB ranges inside the reservation can become huge pages, and only pages touched count
/// as resident, so the resident size stays that of the items written. Elsewhere, and where
/// the kernel declines, this is an ordinary `Vec::with_capacity`.
pub fn with_capacity_on_huge_pages<T>(n: usize) -> Vec<T> {
    let v = Vec::with_capacity(n);
    let bytes = n.saturating_mul(std::mem::size_of::<T>());
    if bytes >= HUGE_PAGE_MIN_BYTES {
        advise_huge_pages(v.as_ptr() as usize, bytes);
    }
    v
}

/// Asks for huge pages over the whole pages inside `start .. start + len` (an allocation
/// not yet touched); failures (no transparent huge pages in this kernel) are ignored.
#[allow(unsafe_code)]
fn advise_huge_pages(start: usize, len: usize) {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: `sysconf` only reads a constant of the system.
        let page = match unsafe { libc::sysconf(libc::_SC_PAGESIZE) } {
            p if p > 0 => p as usize,
            _ => return,
        };
        let first = start.div_ceil(page) * page;
        let end = (start + len) / page * page;
        if end > first {
            // SAFETY: the range lies inside a live allocation that this process owns, and
            // MADV_HUGEPAGE changes only how the kernel backs it with pages, never its
            // contents or its mapping (the call cannot invalidate any pointer).
            unsafe {
                libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (start, len);
}

/// The memory the renderer may use: the machine's physical memory (Linux `MemTotal`), or
/// 2⁴⁰ bytes where that cannot be read.
pub fn budget_bytes() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kb.saturating_mul(1024))
        })
        .unwrap_or(1 << 40)
}

/// A byte count for messages: "12.5 GiB".
pub fn format_bytes(b: u128) -> String {
    const UNITS: [&str; 6] = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB"];
    let mut v = b as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{b} bytes")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

/// Checks that `count` items of `item_bytes` each fit in the budget; `what` names the
/// request ("SPPM's per-pixel state for 100000 x 100000 pixels").
pub fn check(count: u128, item_bytes: u128, what: &str) -> Result<(), String> {
    let need = count.saturating_mul(item_bytes);
    let have = budget_bytes() as u128;
    if need > have {
        return Err(format!(
            "{what} needs {} ({count} x {item_bytes} bytes), more than this machine's {} of memory",
            format_bytes(need),
            format_bytes(have)
        ));
    }
    Ok(())
}

/// A vector of `n` copies of `value`, or an error naming `what` if it cannot be allocated.
pub fn try_filled<T: Clone>(n: usize, value: T, what: &str) -> Result<Vec<T>, String> {
    try_with(n, what, |_| value.clone())
}

/// A vector of `f(0), …, f(n − 1)`, or an error naming `what` if it cannot be allocated.
pub fn try_with<T>(n: usize, what: &str, f: impl FnMut(usize) -> T) -> Result<Vec<T>, String> {
    check(n as u128, std::mem::size_of::<T>().max(1) as u128, what)?;
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| {
        format!(
            "{what} needs {}, which cannot be allocated",
            format_bytes(n as u128 * std::mem::size_of::<T>() as u128)
        )
    })?;
    v.extend((0..n).map(f));
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The smaps entry (a block of lines) of the mapping that holds `addr`.
    #[cfg(target_os = "linux")]
    fn mapping_of(addr: usize) -> Option<String> {
        let smaps = std::fs::read_to_string("/proc/self/smaps").ok()?;
        let mut blocks: Vec<String> = Vec::new();
        for line in smaps.lines() {
            let head = line.split_whitespace().next().unwrap_or("");
            if head.contains('-') && !head.ends_with(':') {
                blocks.push(String::new());
            }
            if let Some(b) = blocks.last_mut() {
                b.push_str(line);
                b.push('\n');
            }
        }
        blocks.into_iter().find(|b| {
            let range = b.split_whitespace().next().unwrap_or("");
            let mut ends = range
                .split('-')
                .map(|x| usize::from_str_radix(x, 16).unwrap_or(0));
            let (lo, hi) = (ends.next().unwrap_or(0), ends.next().unwrap_or(0));
            (lo..hi).contains(&addr)
        })
    }

    #[test]
    fn large_arrays_ask_for_huge_pages_and_small_ones_do_not() {
        let mut big: Vec<u64> = with_capacity_on_huge_pages(4 << 20);
        assert!(big.capacity() >= 4 << 20);
        big.extend((0..4u64 << 20).map(|i| i * 3));
        assert!(big.iter().enumerate().all(|(i, &x)| x == 3 * i as u64));
        let small: Vec<u64> = with_capacity_on_huge_pages(1000);
        assert!(small.capacity() >= 1000);
        #[cfg(target_os = "linux")]
        {
            let thp = std::fs::read_to_string("/sys/kernel/mm/transparent_hugepage/enabled");
            let Ok(mode) = thp else {
                eprintln!("skipped: this kernel has no transparent huge pages");
                return;
            };
            if mode.contains("[never]") {
                eprintln!("skipped: transparent huge pages are off ({})", mode.trim());
                return;
            }
            let Some(m) = mapping_of(big.as_ptr() as usize + (16 << 20)) else {
                eprintln!("skipped: /proc/self/smaps cannot be read");
                return;
            };
            let field = |name: &str| {
                m.lines()
                    .find(|l| l.starts_with(name))
                    .map(|l| l[name.len()..].split_whitespace().collect::<Vec<_>>())
            };
            if let Some(v) = field("THPeligible:") {
                assert_eq!(v, ["1"], "{m}");
            }
            if mode.contains("[madvise]") {
                let flags = field("VmFlags:").unwrap_or_default();
                assert!(flags.contains(&"hg"), "no MADV_HUGEPAGE flag:\n{m}");
            }
        }
    }

    #[test]
    fn requests_beyond_the_machine_are_refused_with_their_size() {
        let e = try_filled(usize::MAX / 16, 0u64, "the test's buffer").unwrap_err();
        assert!(e.contains("the test's buffer needs"), "{e}");
        assert!(e.contains("PiB") || e.contains("TiB"), "{e}");
        let v = try_filled(1000, 7u32, "small").unwrap();
        assert_eq!(v.len(), 1000);
        assert!(v.iter().all(|x| *x == 7));
        assert_eq!(try_with(3, "i", |i| i * 2).unwrap(), vec![0, 2, 4]);
    }

    #[test]
    fn the_budget_is_the_physical_memory() {
        let b = budget_bytes();
        assert!(b >= 1 << 28, "{b}");
        assert_eq!(format_bytes(1536), "1.5 KiB");
        assert_eq!(format_bytes(12), "12 bytes");
    }
}
