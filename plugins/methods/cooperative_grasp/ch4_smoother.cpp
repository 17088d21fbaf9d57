/* The force controller's jerk-limited smoothing (controller.py: ForceController._otg_step), compiled with ruckig.
 *
 * The reference path calls ruckig's Python wheel; this file calls the same
 * ruckig version's C++ sources (vendor/ruckig, unchanged) through the same
 * template the wheel binds (Ruckig<DOFs, StandardVector, throw_error=true>)
 * and transcribes the rest of _otg_step operation for operation: the retry
 * with the unscaled limits, the acceleration-bounded step when ruckig fails
 * twice, and the clip back onto the norm bounds. Compiled without
 * -ffast-math and with -ffp-contract=off (fast_kernel.py), so it gives the
 * reference's doubles bit for bit (tests/ch4/test_fast_kernel.py).
 *
 * One Smoother per controller: it holds ruckig's object (whose state, the
 * last input, decides whether the next update recomputes or continues the
 * trajectory: the reference's Ruckig object behaves the same because it sees
 * the same inputs) and the input parameter that the reference keeps in
 * ForceController._inp. The C kernel calls softlab_ch4_smooth after the
 * controller's arithmetic (softlab_ch4_control_smoothed in ch4_kernel.c).
 */
#include <cmath>
#include <exception>

#include <ruckig/ruckig.hpp>

using namespace ruckig;

namespace {

volatile double two = 2.0;

/* CPython's float ** 2.0: pow of the absolute value (float_pow negates the result for odd exponents only) */
double pypow2(double x) { return std::pow(std::fabs(x), two); }

struct Smoother {
    Ruckig<6, StandardVector, true> otg;
    InputParameter<6> inp;
    OutputParameter<6> out;
    double dt, amax, aamax, jmax, jjmax, vmax, wmax;
    explicit Smoother(double dt_) : otg(dt_), dt(dt_) {}
};

}  // namespace

extern "C" {

/* consts: dt, amax, aamax, jmax, jjmax, vmax, wmax (ForceController._amax ... _wmax) */
void *softlab_ch4_smoother_new(const double *c) {
    try {
        Smoother *s = new Smoother(c[0]);
        s->amax = c[1]; s->aamax = c[2]; s->jmax = c[3]; s->jjmax = c[4]; s->vmax = c[5]; s->wmax = c[6];
        s->inp.control_interface = ControlInterface::Velocity;
        for (int i = 0; i < 6; i++) {
            /* ruckig's InputParameter leaves target_position unset (unused by the velocity interface) but
             * compares it to decide whether to recompute: garbage there (a NaN never equals itself) made the
             * trajectory depend on the heap's contents */
            s->inp.target_position[i] = 0.0;
            s->inp.current_position[i] = 0.0;
            s->inp.current_velocity[i] = 0.0;
            s->inp.current_acceleration[i] = 0.0;
            s->inp.target_acceleration[i] = 0.0;
            s->inp.max_velocity[i] = 1e3;  /* the norm bound is applied to the target instead */
        }
        return s;
    } catch (const std::exception &) {
        return nullptr;
    }
}

void softlab_ch4_smoother_free(void *p) { delete static_cast<Smoother *>(p); }

/* the input's current position, velocity and acceleration (ForceController.reset and _halt set them) */
void softlab_ch4_smoother_set(void *p, const double *pos, const double *vel, const double *acc) {
    Smoother *s = static_cast<Smoother *>(p);
    for (int i = 0; i < 6; i++) {
        if (pos) s->inp.current_position[i] = pos[i];
        s->inp.current_velocity[i] = vel[i];
        s->inp.current_acceleration[i] = acc[i];
    }
}

void softlab_ch4_smoother_get(void *p, double *pos, double *vel, double *acc) {
    Smoother *s = static_cast<Smoother *>(p);
    for (int i = 0; i < 6; i++) {
        pos[i] = s->inp.current_position[i];
        vel[i] = s->inp.current_velocity[i];
        acc[i] = s->inp.current_acceleration[i];
    }
}

/* _otg_step(target, amax, jerk) with the smoother's velocity v and acceleration a (updated in place);
 * returns 1 when ruckig needed the retry (fallback_count) plus 2 when the norm clip acted (clip_count) */
int softlab_ch4_smooth(void *p, const double *target, const double *am, const double *jm, double *v, double *a) {
    Smoother *s = static_cast<Smoother *>(p);
    InputParameter<6> &inp = s->inp;
    OutputParameter<6> &out = s->out;
    int flags = 0;
    for (int i = 0; i < 6; i++) {
        inp.target_velocity[i] = target[i];
        inp.max_acceleration[i] = am[i];
        inp.max_jerk[i] = jm[i];
    }
    int result;
    try {
        result = static_cast<int>(s->otg.update(inp, out));
    } catch (const std::exception &) {
        flags |= 1;
        for (int i = 0; i < 3; i++) {
            inp.max_acceleration[i] = s->amax; inp.max_acceleration[i + 3] = s->aamax;
            inp.max_jerk[i] = s->jmax; inp.max_jerk[i + 3] = s->jjmax;
        }
        try {
            result = static_cast<int>(s->otg.update(inp, out));
        } catch (const std::exception &) {
            result = -1;
        }
    }
    double nv[6], acc[6];
    if (result < 0) {  /* ruckig failed twice: an acceleration-bounded step towards the target */
        for (int i = 0; i < 6; i++) {
            double lim = am[i] * s->dt;
            double d = target[i] - v[i];
            nv[i] = v[i] + (d > lim ? lim : d < -lim ? -lim : d);
        }
        for (int i = 0; i < 6; i++) acc[i] = (nv[i] - v[i]) / s->dt;
        for (int i = 0; i < 6; i++) {
            inp.current_velocity[i] = nv[i];
            inp.current_acceleration[i] = acc[i];
        }
    } else {
        out.pass_to_input(inp);
        for (int i = 0; i < 6; i++) {
            nv[i] = out.new_velocity[i];
            acc[i] = out.new_acceleration[i];
        }
    }
    double n0 = nv[0], n1 = nv[1], n2 = nv[2], n3 = nv[3], n4 = nv[4], n5 = nv[5];
    double vmax = s->vmax, wmax = s->wmax;
    if (n0 * n0 + n1 * n1 + n2 * n2 > vmax * vmax * (1.0 - 1e-9)
            || n3 * n3 + n4 * n4 + n5 * n5 > wmax * wmax * (1.0 - 1e-9)) {
        bool clipped = false;
        for (int g = 0; g < 2; g++) {
            int lo = g == 0 ? 0 : 3;
            double lim = g == 0 ? vmax : wmax;
            /* Python's x ** 2 on floats is libm's pow(|x|, 2.0), which may differ from x * x in the last
             * bit: the call through a volatile exponent keeps the compiler from folding it into x * x */
            double sq = std::sqrt(pypow2(nv[lo]) + pypow2(nv[lo + 1]) + pypow2(nv[lo + 2]));
            if (sq > lim) {
                double k = lim / sq;
                nv[lo] = nv[lo] * k; nv[lo + 1] = nv[lo + 1] * k; nv[lo + 2] = nv[lo + 2] * k;
                double radial = (acc[lo] * nv[lo] + acc[lo + 1] * nv[lo + 1] + acc[lo + 2] * nv[lo + 2]) / (lim * lim);
                if (radial > 0.0) {
                    for (int i = lo; i < lo + 3; i++) acc[i] -= radial * nv[i];
                }
                clipped = true;
            }
        }
        if (clipped) {
            flags |= 2;
            for (int i = 0; i < 6; i++) {
                inp.current_velocity[i] = nv[i];
                inp.current_acceleration[i] = acc[i];
            }
        }
    }
    for (int i = 0; i < 6; i++) {
        v[i] = nv[i];
        a[i] = acc[i];
    }
    return flags;
}

}  /* extern "C" */
