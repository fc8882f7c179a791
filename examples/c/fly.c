/* A C flight stack using the hinged-quad core through its C interface: every allocator in
 * every configuration, then a few hundred control steps through the paper's transitions.
 * Prints every thrust as the bits of its float, so that `examples/capi/examples/reference.rs` (the same
 * sequence through the Rust API) can be compared bit for bit:
 *
 *   cd examples/capi && cargo build --release && cd ../..
 *   cc -std=c11 -O2 -ffp-contract=off -Wall -Wextra -Werror -Iexamples/capi/include \
 *      examples/c/fly.c examples/capi/target/release/libhinged_quad.a -lm -o target/fly
 *   target/fly > c.txt
 *   (cd examples/capi && cargo run --release --example reference) > rust.txt && diff c.txt rust.txt
 *
 * No heap: every object lives in static storage sized by the library's queries. The hostile
 * calls are `adversarial.c`'s. */
#include <math.h>
#include <stdalign.h>
#include <stdio.h>
#include <string.h>

#include "hinged_quad.h"

/* Storage for the library's objects (checked against hq_*_size / hq_*_align at start). */
static alignas(16) uint8_t model_storage[8192];
static alignas(16) uint8_t allocator_storage[4096];
static alignas(16) uint8_t flight_storage[32768];

static uint32_t lcg = 12345u;

/* A number in [0, 1) from 24 random bits (exact in float). */
static float unit(void) {
    lcg = lcg * 1103515245u + 12345u;
    return (float)(lcg >> 8) / 16777216.0f;
}

static uint32_t bits(float x) {
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

static void print4(const char *label, int k, const float u[4]) {
    printf("%s %d: %08x %08x %08x %08x\n", label, k, bits(u[0]), bits(u[1]), bits(u[2]),
           bits(u[3]));
}

static int check(HqStatus s, HqStatus expected, const char *what) {
    if (s != expected) {
        fprintf(stderr, "%s: status %d, expected %d\n", what, (int)s, (int)expected);
        return 1;
    }
    return 0;
}

/* A state estimate near hover at step k (attitude a unit quaternion near level). */
static HqVehicleState state_at(void) {
    HqVehicleState s;
    for (int i = 0; i < 3; i++) {
        s.position_e[i] = 0.2f * (unit() - 0.5f);
        s.velocity_e[i] = 0.4f * (unit() - 0.5f);
        s.angular_velocity_b[i] = 2.0f * (unit() - 0.5f);
        s.angular_acceleration_b[i] = 4.0f * (unit() - 0.5f);
    }
    s.position_e[2] += 1.0f;
    float a = 0.1f * (unit() - 0.5f), b = 0.1f * (unit() - 0.5f), c = 0.4f * (unit() - 0.5f);
    float n = sqrtf(1.0f + a * a + b * b + c * c);
    s.attitude_wxyz[0] = 1.0f / n;
    s.attitude_wxyz[1] = a / n;
    s.attitude_wxyz[2] = b / n;
    s.attitude_wxyz[3] = c / n;
    return s;
}

int main(void) {
    int failures = 0;
    if (hq_model_size() > sizeof model_storage || hq_model_align() > 16 ||
        hq_allocator_size() > sizeof allocator_storage || hq_allocator_align() > 16 ||
        hq_flight_size() > sizeof flight_storage || hq_flight_align() > 16) {
        fprintf(stderr, "storage too small: model %zu, allocator %zu, flight %zu\n",
                hq_model_size(), hq_allocator_size(), hq_flight_size());
        return 2;
    }
    HqVehicleParams params;
    failures += check(hq_params_experimental(&params), HQ_STATUS_OK, "params");

    /* A bad parameter is refused by name. */
    HqVehicleParams bad = params;
    bad.arm_mass_kg = -1.0f;
    HqModel *model = NULL;
    HqError err;
    failures += check(hq_model_init(model_storage, sizeof model_storage, &bad, HQ_BOUNDS_EXACT,
                                    &model, &err),
                      HQ_STATUS_INVALID_PARAMETER, "bad model");
    if (err.field == NULL || strcmp(err.field, "mass.arm_kg") != 0) {
        fprintf(stderr, "bad model: field %s\n", err.field ? err.field : "(null)");
        failures++;
    }
    printf("refused: %s = %g\n", err.field ? err.field : "(null)", err.value);

    failures += check(hq_model_init(model_storage, sizeof model_storage, &params,
                                    HQ_BOUNDS_EXACT, &model, &err),
                      HQ_STATUS_OK, "model");

    /* Every allocator in every configuration: 20 requests each, with a body rate. */
    for (int cfg = 0; cfg < 5; cfg++) {
        for (int method = 0; method < 3; method++) {
            HqAllocator *alloc = NULL;
            failures += check(hq_allocator_init(allocator_storage, sizeof allocator_storage,
                                                model, cfg, method, 0.0, 0.0, &alloc, &err),
                              HQ_STATUS_OK, "allocator");
            for (int k = 0; k < 20; k++) {
                float request[4] = {6.0f + 4.0f * (unit() - 0.5f), 0.4f * (unit() - 0.5f),
                                    0.4f * (unit() - 0.5f), 0.1f * (unit() - 0.5f)};
                float omega[3] = {unit() - 0.5f, unit() - 0.5f, 6.0f * (unit() - 0.5f)};
                HqAllocation a;
                failures += check(hq_allocate(alloc, &request, k % 2 ? &omega : NULL, &a),
                                  HQ_STATUS_OK, "allocate");
                float u[4] = {(float)a.thrusts[0], (float)a.thrusts[1], (float)a.thrusts[2],
                              (float)a.thrusts[3]};
                char label[32];
                snprintf(label, sizeof label, "alloc %d %d", cfg, method);
                print4(label, k, u);
            }
        }
    }

    /* The flight: unfolded, fold arms 2 and 4, an illegal move, unfold, fold all four. */
    HqFlight *flight = NULL;
    failures += check(hq_flight_init(flight_storage, sizeof flight_storage, model, NULL,
                                     &flight, &err),
                      HQ_STATUS_OK, "flight");
    HqSetpoint sp = {{0.0f, 0.0f, 1.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, 0.3f, 0.0f, 0.0f};
    int step = 0;
    const char *script[] = {"fly", "fold_two_arms", "fly", "complete", "fly", "illegal",
                            "unfold_two_arms", "fly_hinged", "complete_rebased", "fly",
                            "begin_fold_four",
                            "advance", "fly", "begin_unfold_four", "complete", "fly"};
    for (size_t i = 0; i < sizeof script / sizeof script[0]; i++) {
        const char *a = script[i];
        if (strcmp(a, "fly") == 0) {
            for (int k = 0; k < 60; k++) {
                HqVehicleState s = state_at();
                HqControlOutput out;
                failures += check(hq_flight_control(flight, &s, &sp, &out), HQ_STATUS_OK,
                                  "control");
                print4("control", step++, out.thrusts);
            }
        } else if (strcmp(a, "fly_hinged") == 0) {
            /* Arms 2 and 4 swinging toward their unfolded stop at 26 rad/s. */
            for (int k = 0; k < 60; k++) {
                HqVehicleState s = state_at();
                float beta = 1.5707964f - 0.026f * (float)k;
                HqHingeState h = {{0.0f, beta, 0.0f, beta}, {0.0f, -26.0f, 0.0f, -26.0f}};
                HqControlOutput out;
                failures += check(hq_flight_control_with_hinges(flight, &s, &sp, &h, &out),
                                  HQ_STATUS_OK, "control_with_hinges");
                print4("control", step++, out.thrusts);
            }
        } else if (strcmp(a, "complete_rebased") == 0) {
            failures += check(hq_flight_complete_rebased(flight, 0.5f, 0.3f), HQ_STATUS_OK, a);
        } else if (strcmp(a, "fold_two_arms") == 0) {
            failures += check(hq_flight_fold_two_arms(flight, HQ_CONFIGURATION_TWO_ARMS_FOLDED24,
                                                      0.3f, 0.3f),
                              HQ_STATUS_OK, a);
        } else if (strcmp(a, "complete") == 0) {
            failures += check(hq_flight_complete(flight), HQ_STATUS_OK, a);
        } else if (strcmp(a, "illegal") == 0) {
            /* Two arms folded: all four cannot fold from here; the state stays, and the
             * flight's last error names the transition. */
            failures += check(hq_flight_begin_fold_four(flight), HQ_STATUS_ILLEGAL_TRANSITION, a);
            HqError last;
            failures += check(hq_flight_last_error(flight, &last), HQ_STATUS_OK, "last error");
            if (last.field == NULL || strcmp(last.field, "begin_fold_four") != 0) {
                fprintf(stderr, "illegal: field %s\n", last.field ? last.field : "(null)");
                failures++;
            }
        } else if (strcmp(a, "unfold_two_arms") == 0) {
            failures += check(hq_flight_unfold_two_arms(flight, 0.3f, 0.3f), HQ_STATUS_OK, a);
        } else if (strcmp(a, "begin_fold_four") == 0) {
            failures += check(hq_flight_begin_fold_four(flight), HQ_STATUS_OK, a);
        } else if (strcmp(a, "advance") == 0) {
            /* Past the fold's timeout: the change completes by itself. */
            failures += check(hq_flight_advance(flight, 1.0f), HQ_STATUS_OK, a);
        } else if (strcmp(a, "begin_unfold_four") == 0) {
            failures += check(hq_flight_begin_unfold_four(flight), HQ_STATUS_OK, a);
        }
        char name[48];
        hq_flight_state_name(flight, name, sizeof name);
        printf("state after %s: %s (configuration %d)\n", a, name,
               (int)hq_flight_configuration(flight));
    }
    /* Ended, the objects are refused (and their storage could be reused). */
    failures += check(hq_flight_deinit(flight), HQ_STATUS_OK, "flight deinit");
    failures += check(hq_flight_advance(flight, 0.0f), HQ_STATUS_BAD_HANDLE, "ended flight");
    failures += check(hq_model_deinit(model), HQ_STATUS_OK, "model deinit");
    if (failures) {
        fprintf(stderr, "%d failures\n", failures);
        return 1;
    }
    return 0;
}
