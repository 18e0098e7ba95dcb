// Output stage: clamp to [-bound, bound] (the action limit and the 80 A rail), saturating.
template <class out_t, class y_t>
out_t limit_action(const y_t& y, const out_t& bound) {
    SPILL_PRAGMA(HLS INLINE)
    out_t a;
    if (y > bound) a = bound;
    else if (y < -bound) a = -bound;
    else a = y;
    return a;
}

}  // namespace spill

#endif
