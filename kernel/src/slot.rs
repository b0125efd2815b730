//! Indexing the full-capacity arrays without a bounds check per access where the capacity
//! allows it (shared by the neighbour search and the force loop).

/// Entry `i` of a full-capacity array, for an `i` the caller knows to be below `N`. When
/// `N` is a power of two the index is masked rather than checked (the same entry, without
/// a compare and branch per access in the force loop); otherwise it is checked as usual.
#[inline(always)]
pub(crate) fn slot<T, const N: usize>(array: &[T; N], i: usize) -> &T {
    debug_assert!(i < N);
    if N.is_power_of_two() {
        &array[i & (N - 1)]
    } else {
        &array[i]
    }
}

/// [`slot`] for writing.
#[inline(always)]
pub(crate) fn slot_mut<T, const N: usize>(array: &mut [T; N], i: usize) -> &mut T {
    debug_assert!(i < N);
    if N.is_power_of_two() {
        &mut array[i & (N - 1)]
    } else {
        &mut array[i]
    }
}
