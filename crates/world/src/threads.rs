//! Per-robot work of one step spread over threads, deterministically (docs/model.md §7.19).
//!
//! A step's sensing, contacts and control are per-robot: each robot's result depends on
//! the state at the start of that phase and changes only that robot (its readings, its
//! bumpers, its own noise stream). Such a phase gives the same bits whichever thread runs
//! which robot and in whatever order, so a run is byte-identical on any number of threads.
//! What does depend on order (the moves, swept one robot after another; the world's own
//! random stream) stays on the calling thread.

/// Robots a thread takes at a time: small enough to balance a step, large enough that
/// handing out work costs little beside it. A phase of fewer than two chunks' robots runs
/// on the calling thread: a thesis colony of 4 robots gains nothing from a pool.
#[cfg(feature = "parallel")]
const CHUNK: usize = 512;

/// Where a step's per-robot phases run: on this thread alone, or on a pool of threads.
#[derive(Clone, Default)]
pub struct Threads {
    #[cfg(feature = "parallel")]
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
}

impl std::fmt::Debug for Threads {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Threads({})", self.count())
    }
}

impl Threads {
    /// `n` threads (1: this thread alone, without a pool). Built without the `parallel`
    /// feature, every phase runs on this thread whatever `n` is.
    pub fn new(n: usize) -> Result<Threads, String> {
        #[cfg(feature = "parallel")]
        if n > 1 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .thread_name(|k| format!("preyswarm-step-{k}"))
                .build()
                .map_err(|e| format!("could not start {n} threads: {e}"))?;
            return Ok(Threads { pool: Some(std::sync::Arc::new(pool)) });
        }
        let _ = n;
        Ok(Threads::default())
    }

    /// The pool a phase over `n` robots runs on: none for fewer than two chunks.
    #[cfg(feature = "parallel")]
    fn pool_for(&self, n: usize) -> Option<&rayon::ThreadPool> {
        self.pool.as_deref().filter(|_| n >= 2 * CHUNK)
    }

    /// How many threads run a phase.
    pub fn count(&self) -> usize {
        #[cfg(feature = "parallel")]
        if let Some(p) = &self.pool {
            return p.current_num_threads();
        }
        1
    }

    /// Calls `f(i, &mut a[i], &mut b[i])` for every `i` (the slices have one length) and
    /// returns the sum of what it returns. `f` must touch nothing shared but through `&`:
    /// the calls may run on any thread in any order, so only a sum whose order does not
    /// matter (integers) keeps a run deterministic.
    pub fn sum2<A, B, S, F>(&self, a: &mut [A], b: &mut [B], f: F) -> S
    where
        A: Send,
        B: Send,
        S: Send + Default + std::ops::Add<Output = S>,
        F: Fn(usize, &mut A, &mut B) -> S + Sync + Send,
    {
        debug_assert_eq!(a.len(), b.len());
        #[cfg(feature = "parallel")]
        if let Some(pool) = self.pool_for(a.len()) {
            use rayon::prelude::*;
            return pool.install(|| {
                a.par_chunks_mut(CHUNK)
                    .zip(b.par_chunks_mut(CHUNK))
                    .enumerate()
                    .map(|(k, (a, b))| sum_in_order(k * CHUNK, a, b, &f))
                    .reduce(S::default, |s, t| s + t)
            });
        }
        sum_in_order(0, a, b, &f)
    }

    /// Calls `f(i, &mut a[i], &mut b[i])` for every `i`, on any thread in any order (see
    /// [`Threads::sum2`]).
    pub fn for_each2<A, B, F>(&self, a: &mut [A], b: &mut [B], f: F)
    where
        A: Send,
        B: Send,
        F: Fn(usize, &mut A, &mut B) + Sync + Send,
    {
        self.sum2(a, b, |i, x, y| {
            f(i, x, y);
            Nothing
        });
    }

    /// Calls `f(i, &mut a[i])` for every `i`, on any thread in any order (see
    /// [`Threads::sum2`]).
    pub fn for_each<A, F>(&self, a: &mut [A], f: F)
    where
        A: Send,
        F: Fn(usize, &mut A) + Sync + Send,
    {
        #[cfg(feature = "parallel")]
        if let Some(pool) = self.pool_for(a.len()) {
            use rayon::prelude::*;
            return pool.install(|| a.par_iter_mut().enumerate().with_min_len(CHUNK).for_each(|(i, x)| f(i, x)));
        }
        a.iter_mut().enumerate().for_each(|(i, x)| f(i, x));
    }
}

impl Threads {
    /// `[f(0), f(1), …, f(n − 1)]`, the calls made on any thread in any order.
    pub fn map<T, F>(&self, n: usize, f: F) -> Vec<T>
    where
        T: Send,
        F: Fn(usize) -> T + Sync + Send,
    {
        #[cfg(feature = "parallel")]
        if let Some(pool) = self.pool_for(n) {
            use rayon::prelude::*;
            // Collected in place, each result written where it belongs: a pool's
            // collection into a `Result` gathers chunks and copies them at the end, which
            // would hold a million robots' controllers twice.
            return pool.install(|| (0..n).into_par_iter().with_min_len(CHUNK).map(&f).collect());
        }
        (0..n).map(f).collect()
    }

    /// As [`Threads::map`] for calls that may fail: the results, or the error
    /// of the lowest `i` whose call fails (the same error on any number of threads). On a
    /// pool the results are gathered in chunks and copied once at the end: for small `T`.
    pub fn try_map<T, E, F>(&self, n: usize, f: F) -> Result<Vec<T>, E>
    where
        T: Send,
        E: Send,
        F: Fn(usize) -> Result<T, E> + Sync + Send,
    {
        #[cfg(feature = "parallel")]
        if let Some(pool) = self.pool_for(n) {
            use rayon::prelude::*;
            let all: Result<Vec<T>, E> = pool.install(|| (0..n).into_par_iter().with_min_len(CHUNK).map(&f).collect());
            // Which failure a pool meets first depends on its threads: name the first.
            return all.or_else(|_| (0..n).map(&f).collect());
        }
        let mut all = Vec::with_capacity(n);
        for i in 0..n {
            all.push(f(i)?);
        }
        Ok(all)
    }
}

/// The sum of calls that return nothing.
#[derive(Default)]
struct Nothing;

impl std::ops::Add for Nothing {
    type Output = Nothing;
    fn add(self, _: Nothing) -> Nothing {
        Nothing
    }
}

/// How many items ahead a phase asks for while it works on one.
const AHEAD: usize = 4;

/// The sum of `f(first + i, &mut a[i], &mut b[i])` over `i`, in order, asking for the
/// items a few ahead while it works on one (they are large, and the processor's own
/// prefetching does not keep up with a step's other reads).
fn sum_in_order<A, B, S, F>(first: usize, a: &mut [A], b: &mut [B], f: &F) -> S
where
    S: Default + std::ops::Add<Output = S>,
    F: Fn(usize, &mut A, &mut B) -> S,
{
    let mut sum = S::default();
    for i in 0..a.len() {
        if let (Some(x), Some(y)) = (a.get(i + AHEAD), b.get(i + AHEAD)) {
            prefetch(x);
            prefetch(y);
        }
        sum = sum + f(first + i, &mut a[i], &mut b[i]);
    }
    sum
}

/// Asks the processor to fetch `x` into its cache (a hint only: it changes no value).
#[inline]
pub(crate) fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let at = x as *const T as *const i8;
        let (first, lines) = cache_lines(at as usize, std::mem::size_of::<T>());
        let line = at.wrapping_sub(at as usize - first);
        // SAFETY: a prefetch is a hint: it never faults, whatever the address, and
        // neither reads into nor writes any value the program sees.
        unsafe {
            for k in 0..lines {
                _mm_prefetch(line.wrapping_add(CACHE_LINE * k), _MM_HINT_T0);
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// The size of a cache line on the processors preyswarm prefetches for, in bytes.
const CACHE_LINE: usize = 64;

/// The cache lines that the `size` bytes from address `at` lie on: the first line's
/// address and how many lines. An item need not start on a line (a 120-byte body at an
/// address 16 past one spans three lines, not two).
#[inline]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn cache_lines(at: usize, size: usize) -> (usize, usize) {
    let first = at & !(CACHE_LINE - 1);
    let last = (at + size.max(1) - 1) & !(CACHE_LINE - 1);
    (first, (last - first) / CACHE_LINE + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prefetch_asks_for_every_line_an_item_lies_on() {
        // A 120-byte body 16 bytes into a line lies on three lines, though 120 < 128.
        assert_eq!(cache_lines(1024 + 16, 120), (1024, 3));
        assert_eq!(cache_lines(1024, 120), (1024, 2));
        assert_eq!(cache_lines(1024 + 63, 1), (1024, 1));
        assert_eq!(cache_lines(1024 + 60, 8), (1024, 2));
        assert_eq!(cache_lines(1024, 0), (1024, 1));
        // Every byte of every placement is on one of the lines asked for.
        for size in [1, 8, 16, 120, 256] {
            for at in 4096..4096 + 64 {
                let (first, lines) = cache_lines(at, size);
                assert_eq!(first % 64, 0);
                assert!(first <= at && at + size <= first + 64 * lines, "{at} {size}");
                assert!(at + size > first + 64 * (lines - 1), "{at} {size}: a line too many");
            }
        }
    }

    #[test]
    fn every_item_is_visited_once_with_its_index_on_any_number_of_threads() {
        for n in [1, 2, 3] {
            let t = Threads::new(n).unwrap();
            let mut a: Vec<u64> = (0..5000).collect();
            let mut b = vec![0u64; 5000];
            let s: u64 = t.sum2(&mut a, &mut b, |i, x, y| {
                *y = *x * 2 + i as u64;
                1
            });
            assert_eq!(s, 5000);
            assert!(b.iter().enumerate().all(|(i, &y)| y == 3 * i as u64));
            t.for_each(&mut b, |i, y| *y -= i as u64);
            assert!(b.iter().enumerate().all(|(i, &y)| y == 2 * i as u64));
            assert_eq!(t.map(5000, |i| 3 * i + 1), (0..5000).map(|i| 3 * i + 1).collect::<Vec<_>>());
            let squares: Result<Vec<usize>, usize> = t.try_map(5000, |i| Ok(i * i));
            assert_eq!(squares.unwrap(), (0..5000).map(|i| i * i).collect::<Vec<_>>());
            let failed: Result<Vec<usize>, usize> = t.try_map(5000, |i| if i % 1500 == 1499 { Err(i) } else { Ok(i) });
            assert_eq!(failed, Err(1499), "the lowest failure on {n} threads");
            #[cfg(feature = "parallel")]
            assert_eq!(t.count(), n);
        }
    }
}
