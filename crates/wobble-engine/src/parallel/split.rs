//! Cutting arrays into disjoint ranges of work, each written by one thread.

/// `K` arrays of one length that the members of a job cut into disjoint ranges (chunks or pieces), each member
/// writing its own (what a crew job cannot get from `split_at_mut` without allocating a list of
/// pieces per stage).
pub(crate) struct DisjointColumns<'a, T, const K: usize> {
    starts: [*mut T; K],
    len: usize,
    _borrow: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: the arrays are borrowed mutably for 'a and handed out only as disjoint ranges, each
// to one thread (hence `T: Send`).
unsafe impl<T: Send, const K: usize> Sync for DisjointColumns<'_, T, K> {}

impl<'a, T, const K: usize> DisjointColumns<'a, T, K> {
    /// Takes the arrays, which must all have the same length.
    pub fn new(columns: [&'a mut [T]; K]) -> Self {
        let len = columns.first().map_or(0, |c| c.len());
        assert!(
            columns.iter().all(|c| c.len() == len),
            "the arrays one job cuts have one length"
        );
        Self {
            starts: columns.map(|c| c.as_mut_ptr()),
            len,
            _borrow: std::marker::PhantomData,
        }
    }

    /// The elements `range` of every array (clamped to the length).
    ///
    /// # Safety
    /// No two calls on one value may be given overlapping ranges while both results live.
    pub unsafe fn cut(&self, range: std::ops::Range<usize>) -> [&'a mut [T]; K] {
        let end = range.end.min(self.len);
        let start = range.start.min(end);
        // SAFETY: `start..end` lies within every array (all are `len` long), and the caller
        // guarantees no other live range overlaps it.
        self.starts
            .map(|p| unsafe { std::slice::from_raw_parts_mut(p.add(start), end - start) })
    }
}

/// Cuts the first `len` elements off `rest` and returns them: one piece of a list that is handed
/// out in pieces of known lengths, front to back.
#[inline]
pub(crate) fn split_front<'a, T>(rest: &mut &'a mut [T], len: usize) -> &'a mut [T] {
    let (front, back) = std::mem::take(rest).split_at_mut(len);
    *rest = back;
    front
}
