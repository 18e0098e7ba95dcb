// Harmonic observer (controllers/observer.py): its float32 tick is spill_observer.h's, on the
// state of one spill (the controller's: a static of the Vitis top, a member of the oneAPI class)
// and the run-time constants `c` (the top's `constants` argument: sizes static, values written
// by the host between spills);
// s = e + 1 and the applied action come in as doubles rounded to float, the action goes out as
// y_t(double(a)) (exact, then y_t's own rounding and overflow). Its float multiply-add lanes:
// the unroll factor of spill_observer.h's row loops, and (Vitis) at most that many float
// multipliers and adders over the whole tick, inlined into this function.
template <class CFG, class e_t, class a_t, class y_t>
void observer(const e_t e[1], const a_t applied[1], bool reset, y_t y[1], spill_obs::State<CFG>& state,
              const CFG& c) {
    SPILL_PRAGMA(HLS INLINE recursive)
    SPILL_PRAGMA(HLS ALLOCATION operation instances = fmul limit = CFG::lanes)
    SPILL_PRAGMA(HLS ALLOCATION operation instances = fadd limit = CFG::lanes)
    const float s = float(e[0].to_double() + 1.0);
    const float a = spill_obs::tick(c, state, reset, s, float(applied[0].to_double()));
    y[0] = y_t(double(a));
}
