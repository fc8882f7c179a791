/* The C interface against a hostile caller: every function with every kind of bad handle
 * (NULL, never initialised, 0xA5-filled, random bytes, misaligned, a memcpy'd copy, another
 * kind of object, the other scalar type, deinitialised, storage reused for another kind),
 * every enum and boolean out of range, NaN, infinite and huge numbers, NULL and misaligned
 * pointers. Each case checks the status, the field the error names (through `err` or
 * `hq_*_last_error`), and that nothing is written where nothing may be (the handle's storage,
 * the outputs). Run under AddressSanitizer and UndefinedBehaviorSanitizer in CI:
 *
 *   cd examples/capi && cargo build --release && cd ../..
 *   cc -std=c11 -O1 -g -Wall -Wextra -Werror -fsanitize=address,undefined \
 *      -fno-sanitize-recover=all -Iexamples/capi/include examples/c/adversarial.c \
 *      examples/capi/target/release/libhinged_quad.a -lm -o target/adversarial
 *   target/adversarial
 *
 * Prints one line per group of cases and exits 0 only if every check held. */
#include <math.h>
#include <stdalign.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hinged_quad.h"

#define STORAGE 65536
static alignas(64) uint8_t model_storage[STORAGE], model64_storage[STORAGE];
static alignas(64) uint8_t allocator_storage[STORAGE], allocator64_storage[STORAGE];
static alignas(64) uint8_t flight_storage[STORAGE], scratch[STORAGE], bad_storage[STORAGE + 64];
static alignas(64) uint8_t before[STORAGE + 64];

static HqVehicleParams P;
static HqModel *model;
static HqModel64 *model64;
static HqAllocator *allocator;
static HqAllocator64 *allocator64;
static HqFlight *flight;

static int checks, failures, group_checks, group_failures;

static const char *str(const char *s) { return s ? s : "(null)"; }

static void fail(const char *what, const char *why) {
    failures++;
    group_failures++;
    fprintf(stderr, "FAIL %s: %s\n", what, why);
}

static void truth(const char *what, int ok, const char *why) {
    checks++;
    group_checks++;
    if (!ok) fail(what, why);
}

static int same_field(const char *a, const char *b) {
    return (a == NULL && b == NULL) || (a && b && strcmp(a, b) == 0);
}

/* The call returned `want` and the error says `want` and names `field`. */
static void expect(const char *what, HqStatus got, const HqError *e, HqStatus want,
                   const char *field) {
    char why[256];
    snprintf(why, sizeof why, "status %d (error %d, field %s), expected %d field %s", (int)got,
             (int)e->status, str(e->field), (int)want, str(field));
    truth(what, got == want && e->status == want && same_field(e->field, field), why);
}

static void begin(void) { group_checks = group_failures = 0; }

static void end(const char *group) {
    printf("%-64s %4d checks, %d failed\n", group, group_checks, group_failures);
}

static int in_box(const float u[4]) {
    for (int i = 0; i < 4; i++)
        if (!(isfinite(u[i]) && u[i] >= P.thrust_min_n && u[i] <= P.thrust_max_n)) return 0;
    return 1;
}

static int in_box64(const double u[4]) {
    for (int i = 0; i < 4; i++)
        if (!(isfinite(u[i]) && u[i] >= P.thrust_min_n && u[i] <= P.thrust_max_n)) return 0;
    return 1;
}

static int all_finite(const double *x, int n) {
    for (int i = 0; i < n; i++)
        if (!isfinite(x[i])) return 0;
    return 1;
}

/* The last error of one of the objects (`last_flight()`, …). */
#define LAST_ERROR_OF(name, function, object)                                                 \
    static HqError name(void) {                                                               \
        HqError e;                                                                            \
        function(object, &e);                                                                 \
        return e;                                                                             \
    }
LAST_ERROR_OF(last_flight, hq_flight_last_error, flight)
LAST_ERROR_OF(last_allocator, hq_allocator_last_error, allocator)
LAST_ERROR_OF(last_allocator64, hq_allocator64_last_error, allocator64)
LAST_ERROR_OF(last_model, hq_model_last_error, model)
LAST_ERROR_OF(last_model64, hq_model64_last_error, model64)

static char state_name[64];
static const char *name_of_state(void) {
    hq_flight_state_name(flight, state_name, sizeof state_name);
    return state_name;
}

static HqVehicleState hover_state(void) {
    HqVehicleState s = {{0, 0, 1}, {0, 0, 0}, {1, 0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    return s;
}

static HqSetpoint hover_setpoint(void) {
    HqSetpoint sp = {{0, 0, 1}, {0, 0, 0}, {0, 0, 0}, 0.3f, 0, 0};
    return sp;
}

/* Builds every object afresh (the flight unfolded). */
static void build(void) {
    HqError e;
    int bad = 0;
    bad |= hq_model_init(model_storage, STORAGE, &P, HQ_BOUNDS_EXACT, &model, &e);
    bad |= hq_model64_init(model64_storage, STORAGE, &P, HQ_BOUNDS_EXACT, &model64, &e);
    bad |= hq_allocator_init(allocator_storage, STORAGE, model, HQ_CONFIGURATION_UNFOLDED,
                             HQ_METHOD_QP_ACTIVE_SET, 0.0, 0.0, &allocator, &e);
    bad |= hq_allocator64_init(allocator64_storage, STORAGE, model64, HQ_CONFIGURATION_UNFOLDED,
                               HQ_METHOD_QP_ACTIVE_SET, 0.0, 0.0, &allocator64, &e);
    bad |= hq_flight_init(flight_storage, STORAGE, model, NULL, &flight, &e);
    if (bad) {
        fprintf(stderr, "could not build the objects\n");
        exit(2);
    }
}

/* ---------------------------------------------------------------------------------------
 * Bad handles. */

enum handle_type { MODEL, MODEL64, ALLOCATOR, ALLOCATOR64, FLIGHT, HANDLE_TYPES };
static const char *const handle_field[] = {"model", "model", "allocator", "allocator", "flight"};
static const char *const handle_type_name[] = {"f32 model", "f64 model", "f32 allocator",
                                               "f64 allocator", "flight"};

static void *good_handle(int type) {
    void *h[] = {model, model64, allocator, allocator64, flight};
    return h[type];
}

static size_t handle_size(int type) {
    size_t s[] = {hq_model_size(), hq_model64_size(), hq_allocator_size(), hq_allocator64_size(),
                  hq_flight_size()};
    return s[type];
}

enum bad_kind {
    BAD_NULL,
    BAD_ZEROED,
    BAD_A5,
    BAD_RANDOM,
    BAD_MISALIGNED,
    BAD_COPY,
    BAD_OTHER_KIND,
    BAD_OTHER_SCALAR,
    BAD_DEINIT,
    BAD_REUSED,
    BAD_KINDS
};
static const char *const bad_name[] = {"NULL",
                                       "never initialised (zeroed)",
                                       "never initialised (0xA5)",
                                       "never initialised (random bytes)",
                                       "misaligned (1 byte into a live one)",
                                       "a memcpy'd copy of a live one",
                                       "another kind of object",
                                       "the other scalar type",
                                       "deinitialised",
                                       "storage reused for another kind"};

/* A bad handle of `kind` for a function that wants a `type`; NULL `*skip` when the kind does
 * not apply (the flight has no f64 twin). The objects are rebuilt first. */
static void *bad_handle(int type, int kind, int *skip) {
    static uint32_t lcg = 2024u;
    *skip = 0;
    build();
    void *good = good_handle(type);
    switch (kind) {
    case BAD_NULL: return NULL;
    case BAD_ZEROED: memset(bad_storage, 0, sizeof bad_storage); return bad_storage;
    case BAD_A5: memset(bad_storage, 0xA5, sizeof bad_storage); return bad_storage;
    case BAD_RANDOM:
        for (size_t i = 0; i < sizeof bad_storage; i++) {
            lcg = lcg * 1103515245u + 12345u;
            bad_storage[i] = (uint8_t)(lcg >> 16);
        }
        return bad_storage;
    case BAD_MISALIGNED: return (uint8_t *)good + 1;
    case BAD_COPY: memcpy(scratch, good, handle_size(type)); return scratch;
    case BAD_OTHER_KIND: return type == FLIGHT ? (void *)model : (void *)flight;
    case BAD_OTHER_SCALAR:
        if (type == FLIGHT) *skip = 1;
        return type == MODEL ? (void *)model64 : type == MODEL64 ? (void *)model
             : type == ALLOCATOR ? (void *)allocator64 : (void *)allocator;
    case BAD_DEINIT: {
        HqStatus s = type == MODEL ? hq_model_deinit(good)
                   : type == MODEL64 ? hq_model64_deinit(good)
                   : type == ALLOCATOR ? hq_allocator_deinit(good)
                   : type == ALLOCATOR64 ? hq_allocator64_deinit(good) : hq_flight_deinit(good);
        truth("deinit", s == HQ_STATUS_OK, "a live handle's deinit failed");
        return good;
    }
    case BAD_REUSED: {
        /* Ended, then its storage given to another kind of object. */
        HqError e;
        HqModel *m2;
        void *st = type == MODEL ? model_storage : type == MODEL64 ? model64_storage
                 : type == ALLOCATOR ? allocator_storage : type == ALLOCATOR64 ? allocator64_storage
                 : flight_storage;
        if (type == MODEL) {
            hq_model_deinit(good);
            HqAllocator *a;
            hq_model_init(scratch, STORAGE, &P, HQ_BOUNDS_EXACT, &m2, &e);
            truth("reuse", hq_allocator_init(st, STORAGE, m2, 0, 0, 0, 0, &a, &e) == HQ_STATUS_OK,
                  "could not reuse the storage");
        } else {
            if (type == MODEL64) hq_model64_deinit(good);
            if (type == ALLOCATOR) hq_allocator_deinit(good);
            if (type == ALLOCATOR64) hq_allocator64_deinit(good);
            if (type == FLIGHT) hq_flight_deinit(good);
            truth("reuse", hq_model_init(st, STORAGE, &P, HQ_BOUNDS_PAPER, &m2, &e) == HQ_STATUS_OK,
                  "could not reuse the storage");
        }
        return good;
    }
    }
    return NULL;
}

/* One call of each function that takes a handle of `type`, with good other arguments.
 * Returns the status; `*out_changed` says whether an output was written. */
static HqStatus call_with(int type, int which, void *h, const char **name, int *out_changed,
                          int *count) {
    HqError e;
    memset(&e, 0x5A, sizeof e);
    HqAllocation a, a0;
    memset(&a, 0x5A, sizeof a);
    a0 = a;
    HqControlOutput o, o0;
    memset(&o, 0x5A, sizeof o);
    o0 = o;
    float g[4] = {-7, -7, -7, -7};
    double g64[4] = {-7, -7, -7, -7};
    float req[4] = {6, 0, 0, 0}, u[4] = {1, 1, 1, 1};
    double req64[4] = {6, 0, 0, 0}, u64[4] = {1, 1, 1, 1};
    HqVehicleState st = hover_state();
    HqSetpoint sp = hover_setpoint();
    HqHingeState hs = {{0, 0, 0, 0}, {0, 0, 0, 0}};
    void *made = (void *)0x1;
    HqStatus s = HQ_STATUS_OK;
    *out_changed = 0;
#define OUT_CHANGED(cond) (*out_changed = (cond))
    switch (type) {
    case MODEL:
        *count = 5;
        switch (which) {
        case 0: *name = "hq_folding_margins"; s = hq_folding_margins(h, 0, &u, NULL, &g); OUT_CHANGED(g[0] != -7); break;
        case 1: *name = "hq_allocator_init (model)"; s = hq_allocator_init(scratch, STORAGE, h, 0, 2, 0, 0, (HqAllocator **)&made, &e); OUT_CHANGED(made != (void *)0x1); break;
        case 2: *name = "hq_flight_init (model)"; s = hq_flight_init(scratch, STORAGE, h, NULL, (HqFlight **)&made, &e); OUT_CHANGED(made != (void *)0x1); break;
        case 3: *name = "hq_model_last_error"; s = hq_model_last_error(h, &e); break;
        case 4: *name = "hq_model_deinit"; s = hq_model_deinit(h); break;
        }
        break;
    case MODEL64:
        *count = 4;
        switch (which) {
        case 0: *name = "hq_folding_margins64"; s = hq_folding_margins64(h, 0, &u64, NULL, &g64); OUT_CHANGED(g64[0] != -7); break;
        case 1: *name = "hq_allocator64_init (model)"; s = hq_allocator64_init(scratch, STORAGE, h, 0, 2, 0, 0, (HqAllocator64 **)&made, &e); OUT_CHANGED(made != (void *)0x1); break;
        case 2: *name = "hq_model64_last_error"; s = hq_model64_last_error(h, &e); break;
        case 3: *name = "hq_model64_deinit"; s = hq_model64_deinit(h); break;
        }
        break;
    case ALLOCATOR:
        *count = 3;
        switch (which) {
        case 0: *name = "hq_allocate"; s = hq_allocate(h, &req, NULL, &a); OUT_CHANGED(memcmp(&a, &a0, sizeof a) != 0); break;
        case 1: *name = "hq_allocator_last_error"; s = hq_allocator_last_error(h, &e); break;
        case 2: *name = "hq_allocator_deinit"; s = hq_allocator_deinit(h); break;
        }
        break;
    case ALLOCATOR64:
        *count = 3;
        switch (which) {
        case 0: *name = "hq_allocate64"; s = hq_allocate64(h, &req64, NULL, &a); OUT_CHANGED(memcmp(&a, &a0, sizeof a) != 0); break;
        case 1: *name = "hq_allocator64_last_error"; s = hq_allocator64_last_error(h, &e); break;
        case 2: *name = "hq_allocator64_deinit"; s = hq_allocator64_deinit(h); break;
        }
        break;
    case FLIGHT:
        *count = 16;
        switch (which) {
        case 0: *name = "hq_flight_control"; s = hq_flight_control(h, &st, &sp, &o); OUT_CHANGED(memcmp(&o, &o0, sizeof o) != 0); break;
        case 1: *name = "hq_flight_control_with_hinges"; s = hq_flight_control_with_hinges(h, &st, &sp, &hs, &o); OUT_CHANGED(memcmp(&o, &o0, sizeof o) != 0); break;
        case 2: *name = "hq_flight_advance"; s = hq_flight_advance(h, 0.01f); break;
        case 3: *name = "hq_flight_complete"; s = hq_flight_complete(h); break;
        case 4: *name = "hq_flight_complete_rebased"; s = hq_flight_complete_rebased(h, 0, 0); break;
        case 5: *name = "hq_flight_fold_two_arms"; s = hq_flight_fold_two_arms(h, 1, 0, 0); break;
        case 6: *name = "hq_flight_unfold_two_arms"; s = hq_flight_unfold_two_arms(h, 0, 0); break;
        case 7: *name = "hq_flight_begin_fold_four"; s = hq_flight_begin_fold_four(h); break;
        case 8: *name = "hq_flight_begin_unfold_four"; s = hq_flight_begin_unfold_four(h); break;
        case 9: *name = "hq_flight_land"; s = hq_flight_land(h); break;
        case 10: *name = "hq_flight_take_off"; s = hq_flight_take_off(h); break;
        case 11: *name = "hq_flight_grasp"; s = hq_flight_grasp(h); break;
        case 12: *name = "hq_flight_last_error"; s = hq_flight_last_error(h, &e); break;
        case 13: *name = "hq_flight_deinit"; s = hq_flight_deinit(h); break;
        case 14: *name = "hq_flight_configuration"; s = hq_flight_configuration(h) == -2 ? HQ_STATUS_BAD_HANDLE : HQ_STATUS_OK; break;
        case 15: {
            *name = "hq_flight_state_name";
            char b[16];
            memset(b, 'X', sizeof b);
            size_t n = hq_flight_state_name(h, b, sizeof b);
            s = n == 0 && b[0] == 0 ? HQ_STATUS_BAD_HANDLE : HQ_STATUS_OK;
            break;
        }
        }
        break;
    }
#undef OUT_CHANGED
    /* The set-up functions and hq_*_last_error say it in `err` too. */
    int reports = strstr(*name, "_init") != NULL || strstr(*name, "last_error") != NULL;
    if (reports && s != HQ_STATUS_OK) {
        const char *want = strstr(*name, "(model)") ? "model" : handle_field[type];
        char what[160];
        snprintf(what, sizeof what, "%s: err", *name);
        expect(what, s, &e, HQ_STATUS_BAD_HANDLE, want);
    }
    return s;
}

static void bad_handles(void) {
    for (int type = 0; type < HANDLE_TYPES; type++) {
        begin();
        int count = 1;
        for (int which = 0; which < count; which++) {
            for (int kind = 0; kind < BAD_KINDS; kind++) {
                int skip;
                void *h = bad_handle(type, kind, &skip);
                if (skip) continue;
                /* The handle's own bytes must not change (nothing is written through it). */
                size_t n = handle_size(type);
                int readable = h != NULL && kind != BAD_MISALIGNED;
                if (readable) memcpy(before, h, n);
                const char *name = "";
                int changed;
                HqStatus s = call_with(type, which, h, &name, &changed, &count);
                char what[200];
                snprintf(what, sizeof what, "%s with %s", name, bad_name[kind]);
                char why[160];
                snprintf(why, sizeof why, "status %d, expected HQ_STATUS_BAD_HANDLE", (int)s);
                truth(what, s == HQ_STATUS_BAD_HANDLE, why);
                truth(what, !changed, "an output was written");
                if (readable)
                    truth(what, memcmp(before, h, n) == 0,
                          "the handle's storage changed");
                /* The handle's last error says it is bad, naming it. */
                HqError e;
                HqStatus ls = type == MODEL ? hq_model_last_error(h, &e)
                            : type == MODEL64 ? hq_model64_last_error(h, &e)
                            : type == ALLOCATOR ? hq_allocator_last_error(h, &e)
                            : type == ALLOCATOR64 ? hq_allocator64_last_error(h, &e)
                            : hq_flight_last_error(h, &e);
                snprintf(what, sizeof what, "last error after %s with %s", name, bad_name[kind]);
                expect(what, ls, &e, HQ_STATUS_BAD_HANDLE, handle_field[type]);
            }
        }
        /* The flight given where a model is expected, for the set-up functions. */
        if (type == FLIGHT) {
            build();
            HqError e;
            HqAllocator *a;
            HqFlight *f;
            expect("hq_allocator_init with a flight for the model",
                   hq_allocator_init(scratch, STORAGE, (HqModel *)flight, 0, 2, 0, 0, &a, &e), &e,
                   HQ_STATUS_BAD_HANDLE, "model");
            expect("hq_flight_init with a flight for the model",
                   hq_flight_init(scratch, STORAGE, (HqModel *)flight, NULL, &f, &e), &e,
                   HQ_STATUS_BAD_HANDLE, "model");
        }
        char group[96];
        snprintf(group, sizeof group, "bad %s handles (%d kinds) in every function taking one",
                 handle_type_name[type], BAD_KINDS);
        end(group);
    }
    /* A flight stack's own copy: the original keeps flying, the copy is refused. */
    begin();
    build();
    memcpy(scratch, flight, hq_flight_size());
    HqVehicleState st = hover_state();
    HqSetpoint sp = hover_setpoint();
    HqControlOutput o;
    truth("the original after a copy", hq_flight_control(flight, &st, &sp, &o) == HQ_STATUS_OK && in_box(o.thrusts),
          "the original no longer flies");
    truth("the copy", hq_flight_control((HqFlight *)scratch, &st, &sp, &o) == HQ_STATUS_BAD_HANDLE,
          "a memcpy'd flight was accepted");
    /* Deinit twice, and objects built from an ended model stay valid. */
    truth("deinit twice", hq_model_deinit(model) == HQ_STATUS_OK && hq_model_deinit(model) == HQ_STATUS_BAD_HANDLE,
          "a second deinit was accepted");
    float req[4] = {6, 0, 0, 0};
    HqAllocation a;
    truth("an allocator of an ended model", hq_allocate(allocator, &req, NULL, &a) == HQ_STATUS_OK && in_box64(a.thrusts),
          "the allocator depends on the model's storage");
    truth("a flight of an ended model", hq_flight_control(flight, &st, &sp, &o) == HQ_STATUS_OK && in_box(o.thrusts),
          "the flight depends on the model's storage");
    HqError e;
    expect("hq_flight_last_error with out NULL", hq_flight_last_error(flight, NULL), &(HqError){HQ_STATUS_BAD_ARGUMENT, NULL, 0, -1},
           HQ_STATUS_BAD_ARGUMENT, NULL);
    truth("hq_flight_last_error with out misaligned",
          hq_flight_last_error(flight, (HqError *)(scratch + 1)) == HQ_STATUS_BAD_ARGUMENT, "accepted");
    truth("hq_flight_last_error", hq_flight_last_error(flight, &e) == HQ_STATUS_OK && e.status == HQ_STATUS_OK && e.field == NULL,
          "a good flight's last error is not OK");
    end("a memcpy'd flight, deinit twice, objects outliving their model");
}

/* ---------------------------------------------------------------------------------------
 * Vehicle parameters. */

struct member {
    size_t offset;
    int count;
    const char *name;
    const char *path[6];
};
#define M1(m, p) {offsetof(HqVehicleParams, m), 1, #m, {p}}
#define MN(m, n, p) {offsetof(HqVehicleParams, m), n, #m, {p}}
static const struct member members[] = {
    M1(gravity_m_s2, "gravity_m_s2"),
    M1(arm_mass_kg, "mass.arm_kg"),
    M1(body_mass_kg, "mass.body_kg"),
    MN(arm_inertia_kg_m2, 9, "arm.inertia_kg_m2"),
    MN(propeller_from_arm_com_m, 3, "arm.propeller_from_arm_com_m"),
    MN(hinge_from_arm_com_m, 3, "arm.hinge_from_arm_com_m"),
    MN(body_com_from_hinge_1_m, 3, "body.com_from_hinge_1_m"),
    M1(arm_angle_rad, "body.arm_angle_rad"),
    M1(kappa_forward_m, "propeller.kappa_forward_m"),
    M1(kappa_reverse_m, "propeller.kappa_reverse_m"),
    M1(thrust_min_n, "propeller.thrust_min_n"),
    M1(thrust_max_n, "propeller.thrust_max_n"),
    M1(thrust_design_reverse_n, "propeller.thrust_design_reverse_n"),
    MN(inertia_unfolded_kg_m2, 9, "inertia.unfolded_kg_m2"),
    MN(inertia_two_arms_folded_24_kg_m2, 9, "inertia.two_arms_folded_24_kg_m2"),
    MN(inertia_two_arms_folded_13_kg_m2, 9, "inertia.two_arms_folded_13_kg_m2"),
    MN(inertia_four_arms_folded_kg_m2, 9, "inertia.four_arms_folded_kg_m2"),
    M1(payload_mass_kg, "payload.mass_kg"),
    MN(payload_com_from_body_com_m, 3, "payload.com_from_body_com_m"),
    MN(payload_vehicle_inertia_kg_m2, 9, "payload.vehicle_inertia_kg_m2"),
    {offsetof(HqVehicleParams, attitude_costs), 6, "attitude_costs",
     {"attitude_costs.roll_pitch_rad2", "attitude_costs.yaw_rad2",
      "attitude_costs.roll_pitch_rate_s2_rad2", "attitude_costs.yaw_rate_s2_rad2",
      "attitude_costs.thrust_forward_n2", "attitude_costs.thrust_reverse_n2"}},
    {offsetof(HqVehicleParams, transition_times_s), 4, "transition_times_s",
     {"transition_times.fold_two_arms_s", "transition_times.unfold_two_arms_s",
      "transition_times.fold_four_arms_s", "transition_times.unfold_four_arms_s"}},
};

static void vehicle_parameters(void) {
    begin();
    const float bad[] = {NAN, INFINITY, -INFINITY};
    const char *const bad_text[] = {"NaN", "inf", "-inf"};
    for (int f64 = 0; f64 < 2; f64++)
        for (int derived = 0; derived < 2; derived++)
            for (size_t m = 0; m < sizeof members / sizeof members[0]; m++)
                for (int k = 0; k < members[m].count; k++)
                    for (int v = 0; v < 3; v++) {
                        HqVehicleParams q = P;
                        q.inertia_derived = (uint8_t)derived;
                        ((float *)((char *)&q + members[m].offset))[k] = bad[v];
                        HqError e;
                        HqModel *mm;
                        HqModel64 *mm64;
                        HqStatus s = f64 ? hq_model64_init(scratch, STORAGE, &q, HQ_BOUNDS_EXACT, &mm64, &e)
                                         : hq_model_init(scratch, STORAGE, &q, HQ_BOUNDS_EXACT, &mm, &e);
                        char what[160];
                        snprintf(what, sizeof what, "hq_model%s_init, inertia %s, %s[%d] = %s",
                                 f64 ? "64" : "", derived ? "derived" : "measured", members[m].name, k,
                                 bad_text[v]);
                        const char *path = members[m].count > 1 && members[m].path[1] ? members[m].path[k]
                                                                                     : members[m].path[0];
                        expect(what, s, &e, HQ_STATUS_INVALID_PARAMETER, path);
                    }
    /* Without a payload its fields are ignored (documented), whatever they hold. */
    HqVehicleParams q = P;
    q.has_payload = 0;
    q.payload_mass_kg = NAN;
    q.payload_com_from_body_com_m[1] = INFINITY;
    HqError e;
    HqModel *mm;
    expect("no payload, payload fields NaN", hq_model_init(scratch, STORAGE, &q, HQ_BOUNDS_EXACT, &mm, &e), &e,
           HQ_STATUS_OK, NULL);
    end("every vehicle parameter NaN, inf, -inf (f32 and f64, both inertia sources)");

    begin();
    /* Huge finite values: refused naming a field, or accepted and then every allocator's
     * hover answer is in the thrust box. */
    const float huge[] = {3e38f, -3e38f};
    for (size_t m = 0; m < sizeof members / sizeof members[0]; m++)
        for (int k = 0; k < members[m].count; k++)
            for (int v = 0; v < 2; v++) {
                HqVehicleParams h = P;
                ((float *)((char *)&h + members[m].offset))[k] = huge[v];
                HqModel *hm;
                HqStatus s = hq_model_init(scratch, STORAGE, &h, HQ_BOUNDS_EXACT, &hm, &e);
                char what[160];
                snprintf(what, sizeof what, "hq_model_init, %s[%d] = %g", members[m].name, k, (double)huge[v]);
                if (s != HQ_STATUS_OK) {
                    truth(what, e.status == s && e.field != NULL, "an error that names no field");
                    continue;
                }
                for (int cfg = 0; cfg < 5; cfg++)
                    for (int method = 0; method < 3; method++) {
                        HqAllocator *ha;
                        HqStatus as = hq_allocator_init(allocator_storage, STORAGE, hm, cfg, method, 0, 0, &ha, &e);
                        if (as != HQ_STATUS_OK) {
                            truth(what, e.status == as && e.field != NULL, "an allocator error that names no field");
                            continue;
                        }
                        float req[4] = {6, 0, 0, 0};
                        HqAllocation a;
                        HqStatus rs = hq_allocate(ha, &req, NULL, &a);
                        HqError le;
                        hq_allocator_last_error(ha, &le);
                        int box = 1;
                        for (int i = 0; i < 4; i++)
                            box &= isfinite(a.thrusts[i]) && a.thrusts[i] >= h.thrust_min_n && a.thrusts[i] <= h.thrust_max_n;
                        truth(what, rs == HQ_STATUS_OK ? box : (le.field != NULL && box),
                              "an answer outside the box or an error without field");
                    }
            }
    end("every vehicle parameter +-3e38: an error naming a field, or answers in the box");

    begin();
    uint8_t flags[] = {2, 7, 255};
    for (int i = 0; i < 3; i++) {
        char what[96];
        q = P;
        q.has_payload = flags[i];
        snprintf(what, sizeof what, "has_payload = %d", flags[i]);
        expect(what, hq_model_init(scratch, STORAGE, &q, HQ_BOUNDS_EXACT, &mm, &e), &e, HQ_STATUS_BAD_ARGUMENT, "has_payload");
        truth(what, e.value == flags[i], "the value is not the flag's");
        q = P;
        q.inertia_derived = flags[i];
        snprintf(what, sizeof what, "inertia_derived = %d", flags[i]);
        expect(what, hq_model_init(scratch, STORAGE, &q, HQ_BOUNDS_EXACT, &mm, &e), &e, HQ_STATUS_BAD_ARGUMENT, "inertia_derived");
        HqModel64 *m64;
        expect(what, hq_model64_init(scratch, STORAGE, &q, HQ_BOUNDS_EXACT, &m64, &e), &e, HQ_STATUS_BAD_ARGUMENT, "inertia_derived");
    }
    int bounds[] = {2, -1, 1000};
    for (int i = 0; i < 3; i++) {
        char what[64];
        snprintf(what, sizeof what, "bounds = %d", bounds[i]);
        expect(what, hq_model_init(scratch, STORAGE, &P, bounds[i], &mm, &e), &e, HQ_STATUS_BAD_ARGUMENT, "bounds");
    }
    expect("storage NULL", hq_model_init(NULL, STORAGE, &P, 1, &mm, &e), &e, HQ_STATUS_BAD_ARGUMENT, "storage");
    expect("storage misaligned", hq_model_init(scratch + 1, STORAGE - 1, &P, 1, &mm, &e), &e, HQ_STATUS_BAD_ARGUMENT, "storage");
    expect("size too small", hq_model_init(scratch, hq_model_size() - 1, &P, 1, &mm, &e), &e, HQ_STATUS_BAD_ARGUMENT, "size");
    truth("size too small", e.value == (double)(hq_model_size() - 1), "the value is not the size");
    expect("out NULL", hq_model_init(scratch, STORAGE, &P, 1, NULL, &e), &e, HQ_STATUS_BAD_ARGUMENT, "out");
    expect("params NULL", hq_model_init(scratch, STORAGE, NULL, 1, &mm, &e), &e, HQ_STATUS_BAD_ARGUMENT, "params");
    expect("params misaligned", hq_model_init(scratch, STORAGE, (const HqVehicleParams *)(bad_storage + 2), 1, &mm, &e), &e,
           HQ_STATUS_BAD_ARGUMENT, "params");
    truth("err NULL", hq_model_init(scratch, STORAGE, NULL, 1, &mm, NULL) == HQ_STATUS_BAD_ARGUMENT, "wrong status");
    truth("err misaligned", hq_model_init(scratch, STORAGE, NULL, 1, &mm, (HqError *)(bad_storage + 1)) == HQ_STATUS_BAD_ARGUMENT,
          "wrong status");
    expect("a good model", hq_model_init(scratch, STORAGE, &P, 1, &mm, &e), &e, HQ_STATUS_OK, NULL);
    truth("hq_params_experimental(NULL)", hq_params_experimental(NULL) == HQ_STATUS_BAD_ARGUMENT, "accepted");
    truth("hq_params_experimental(misaligned)", hq_params_experimental((HqVehicleParams *)(bad_storage + 1)) == HQ_STATUS_BAD_ARGUMENT,
          "accepted");
    end("model set-up: flags, bounds, storage, size, NULL and misaligned pointers");
}

/* ---------------------------------------------------------------------------------------
 * Inertia findings: the measured inertias against the parts. */

static void inertia_findings(void) {
    begin();
    HqInertiaFinding f[8];
    size_t n = 99;
    build();
    truth("experimental vehicle", hq_model_inertia_findings(model, f, 8, &n) == HQ_STATUS_OK && n == 0,
          "the embedded vehicle has findings");
    /* The source's printed sign: the CAD product of inertia where the tensor entry belongs. */
    HqVehicleParams q = P;
    q.inertia_two_arms_folded_24_kg_m2[0][1] = -q.inertia_two_arms_folded_24_kg_m2[0][1];
    q.inertia_two_arms_folded_24_kg_m2[1][0] = -q.inertia_two_arms_folded_24_kg_m2[1][0];
    HqModel *mm;
    HqError e;
    expect("printed sign builds", hq_model_init(scratch, STORAGE, &q, HQ_BOUNDS_EXACT, &mm, &e), &e, HQ_STATUS_OK, NULL);
    /* One finding per product (the upper triangle of the symmetric tensor). */
    truth("printed sign found", hq_model_inertia_findings(mm, f, 8, &n) == HQ_STATUS_OK && n == 1, "not one finding");
    int found = 0;
    for (size_t k = 0; k < n && k < 8; k++) {
        found += f[k].kind == 2 && f[k].configuration == HQ_CONFIGURATION_TWO_ARMS_FOLDED24 && f[k].row == 0 && f[k].col == 1 &&
                 same_field(f[k].field, "inertia.two_arms_folded_24_kg_m2") && f[k].measured < 0.0 && f[k].derived > 0.0;
    }
    truth("printed sign named", found == 1, "the findings do not name the entries");
    truth("capacity 0 counts", hq_model_inertia_findings(mm, NULL, 0, &n) == HQ_STATUS_OK && n == 1, "wrong count");
    truth("capacity 1 writes one", hq_model_inertia_findings(mm, f, 1, &n) == HQ_STATUS_OK && n == 1, "wrong count");
    truth("count NULL", hq_model_inertia_findings(mm, f, 8, NULL) == HQ_STATUS_BAD_ARGUMENT, "accepted");
    truth("out NULL", hq_model_inertia_findings(mm, NULL, 8, &n) == HQ_STATUS_BAD_ARGUMENT, "accepted");
    truth("model NULL", hq_model_inertia_findings(NULL, f, 8, &n) == HQ_STATUS_BAD_HANDLE, "accepted");
    truth("an allocator as model", hq_model_inertia_findings((const HqModel *)allocator, f, 8, &n) == HQ_STATUS_BAD_HANDLE,
          "accepted");
    hq_model_deinit(mm);
    truth("ended model", hq_model_inertia_findings(mm, f, 8, &n) == HQ_STATUS_BAD_HANDLE, "accepted");
    end("inertia findings: none on the embedded vehicle, the printed sign named, counts, bad arguments and handles");
}

/* ---------------------------------------------------------------------------------------
 * Allocators. */

static void allocators(void) {
    begin();
    build();
    HqError e;
    HqAllocator *a;
    HqAllocator64 *a64;
    const double margins[] = {NAN, INFINITY, -INFINITY, -1.0, -1e-300, 1e300, 1e308};
    for (int i = 0; i < 7; i++) {
        char what[96];
        int f32_only = margins[i] > 3.4e38; /* finite in f64, infinite in f32 */
        snprintf(what, sizeof what, "folding_margin = %g", margins[i]);
        expect(what, hq_allocator_init(scratch, STORAGE, model, 1, 2, margins[i], 0, &a, &e), &e,
               HQ_STATUS_ALLOCATOR_SETUP, "allocation.folding_margin");
        truth(what, isnan(margins[i]) ? isnan(e.value) : e.value == margins[i], "the value is not the margin");
        if (!f32_only) {
            expect(what, hq_allocator64_init(scratch, STORAGE, model64, 1, 2, margins[i], 0, &a64, &e), &e,
                   HQ_STATUS_ALLOCATOR_SETUP, "allocation.folding_margin");
            truth(what, isnan(margins[i]) ? isnan(e.value) : e.value == margins[i], "the value is not the margin");
        }
        snprintf(what, sizeof what, "idle_margin = %g", margins[i]);
        expect(what, hq_allocator_init(scratch, STORAGE, model, 1, 2, 0, margins[i], &a, &e), &e,
               HQ_STATUS_ALLOCATOR_SETUP, "allocation.idle_margin");
        if (!f32_only)
            expect(what, hq_allocator64_init(scratch, STORAGE, model64, 1, 2, 0, margins[i], &a64, &e), &e,
                   HQ_STATUS_ALLOCATOR_SETUP, "allocation.idle_margin");
    }
    int configurations[] = {5, -1, 1 << 30};
    for (int i = 0; i < 3; i++) {
        char what[64];
        snprintf(what, sizeof what, "configuration = %d", configurations[i]);
        expect(what, hq_allocator_init(scratch, STORAGE, model, configurations[i], 2, 0, 0, &a, &e), &e,
               HQ_STATUS_BAD_ARGUMENT, "configuration");
        expect(what, hq_allocator64_init(scratch, STORAGE, model64, configurations[i], 2, 0, 0, &a64, &e), &e,
               HQ_STATUS_BAD_ARGUMENT, "configuration");
        snprintf(what, sizeof what, "method = %d", configurations[i] == 5 ? 3 : configurations[i]);
        expect(what, hq_allocator_init(scratch, STORAGE, model, 0, configurations[i] == 5 ? 3 : configurations[i], 0, 0, &a, &e),
               &e, HQ_STATUS_BAD_ARGUMENT, "method");
    }
    HqVehicleParams q = P;
    q.has_payload = 0;
    HqModel *bare;
    hq_model_init(scratch + 32768, 32768, &q, 1, &bare, &e);
    expect("the payload configuration without a payload", hq_allocator_init(scratch, 32768, bare, 4, 2, 0, 0, &a, &e), &e,
           HQ_STATUS_MISSING_CONFIGURATION, "configuration");
    truth("the payload configuration without a payload", e.configuration == 4, "wrong configuration");
    expect("storage NULL", hq_allocator_init(NULL, STORAGE, model, 0, 2, 0, 0, &a, &e), &e, HQ_STATUS_BAD_ARGUMENT, "storage");
    expect("storage misaligned", hq_allocator_init(scratch + 4, STORAGE - 4, model, 0, 2, 0, 0, &a, &e), &e,
           HQ_STATUS_BAD_ARGUMENT, "storage");
    expect("size too small", hq_allocator_init(scratch, hq_allocator_size() - 1, model, 0, 2, 0, 0, &a, &e), &e,
           HQ_STATUS_BAD_ARGUMENT, "size");
    expect("out NULL", hq_allocator_init(scratch, STORAGE, model, 0, 2, 0, 0, NULL, &e), &e, HQ_STATUS_BAD_ARGUMENT, "out");
    expect("storage = the model's", hq_allocator_init(model_storage, STORAGE, model, 0, 2, 0, 0, &a, &e), &e,
           HQ_STATUS_BAD_ARGUMENT, "storage");
    expect("storage overlapping the model's end",
           hq_allocator_init(model_storage + ((hq_model_size() - 8) & ~(size_t)63), STORAGE / 2, model, 0, 2, 0, 0, &a, &e), &e,
           HQ_STATUS_BAD_ARGUMENT, "storage");
    HqStatus ms = hq_folding_margins(model, 0, &(float[4]){1, 1, 1, 1}, NULL, &(float[4]){0});
    truth("the model after the refused overlaps", ms == HQ_STATUS_OK, "the model was damaged");
    end("allocator set-up: margins, enums, missing configuration, storage");

    begin();
    build();
    HqAllocation out, sentinel;
    memset(&sentinel, 0x5A, sizeof sentinel);
    const float bad[] = {NAN, INFINITY, -INFINITY};
    for (int v = 0; v < 3; v++)
        for (int k = 0; k < 4; k++) {
            char what[96];
            float req[4] = {6, 0, 0, 0};
            req[k] = bad[v];
            snprintf(what, sizeof what, "hq_allocate request[%d] = %g", k, (double)bad[v]);
            HqStatus s = hq_allocate(allocator, &req, NULL, &out);
            HqError le = last_allocator();
            expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "request");
            truth(what, out.status == 2 && in_box64(out.thrusts), "not the safe answer");
            double req64[4] = {6, 0, 0, 0};
            req64[k] = bad[v];
            s = hq_allocate64(allocator64, &req64, NULL, &out);
            le = last_allocator64();
            expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "request");
            truth(what, out.status == 2 && in_box64(out.thrusts), "not the safe answer (f64)");
            if (k < 3) {
                float w[3] = {0, 0, 0};
                w[k] = bad[v];
                float good[4] = {6, 0, 0, 0};
                snprintf(what, sizeof what, "hq_allocate omega_b[%d] = %g", k, (double)bad[v]);
                s = hq_allocate(allocator, &good, &w, &out);
                le = last_allocator();
                expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "omega_b");
                truth(what, out.status == 2 && in_box64(out.thrusts), "not the safe answer");
                double w64[3] = {0, 0, 0};
                w64[k] = bad[v];
                double good64[4] = {6, 0, 0, 0};
                s = hq_allocate64(allocator64, &good64, &w64, &out);
                le = last_allocator64();
                expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "omega_b");
            }
        }
    /* Rates whose c(ω) overflows: refused naming the rates; the answer is the safe one. */
    float big_w[3] = {3e38f, 0, 0};
    float hover[4] = {6, 0, 0, 0};
    HqStatus s = hq_allocate(allocator, &hover, &big_w, &out);
    HqError le = last_allocator();
    expect("hq_allocate omega_b = 3e38", s, &le, HQ_STATUS_BAD_ARGUMENT, "omega_b");
    truth("hq_allocate omega_b = 3e38", in_box64(out.thrusts), "thrusts outside the box");
    double big_w64[3] = {1e300, 0, 0}, hover64[4] = {6, 0, 0, 0};
    s = hq_allocate64(allocator64, &hover64, &big_w64, &out);
    le = last_allocator64();
    expect("hq_allocate64 omega_b = 1e300", s, &le, HQ_STATUS_BAD_ARGUMENT, "omega_b");
    /* Huge finite requests and rates: answered, in the box, every output finite. */
    const float huge[] = {3e38f, -3e38f, 1e20f, -1e20f};
    for (int m = 0; m < 3; m++) {
        HqAllocator *ha;
        HqAllocator64 *ha64;
        hq_allocator_init(scratch, STORAGE, model, 1, m, 0, 0, &ha, &e);
        hq_allocator64_init(scratch + 32768, 32768, model64, 1, m, 0, 0, &ha64, &e);
        for (int v = 0; v < 4; v++)
            for (int k = 0; k < 4; k++) {
                char what[96];
                float req[4] = {6, 0, 0, 0};
                req[k] = huge[v];
                snprintf(what, sizeof what, "method %d request[%d] = %g", m, k, (double)huge[v]);
                s = hq_allocate(ha, &req, NULL, &out);
                HqError he;
                hq_allocator_last_error(ha, &he);
                expect(what, s, &he, HQ_STATUS_OK, NULL);
                truth(what, in_box64(out.thrusts) && all_finite(out.raw_thrusts, 4) && all_finite(out.achieved, 4) &&
                                all_finite(out.shortfall, 4) && isfinite(out.holding_shortfall_nm),
                      "an output not finite or outside the box");
                double req64[4] = {6, 0, 0, 0};
                req64[k] = v < 2 ? huge[v] * 1e269 : huge[v];
                s = hq_allocate64(ha64, &req64, NULL, &out);
                hq_allocator64_last_error(ha64, &he);
                expect(what, s, &he, HQ_STATUS_OK, NULL);
                truth(what, in_box64(out.thrusts) && all_finite(out.raw_thrusts, 4) && all_finite(out.achieved, 4) &&
                                all_finite(out.shortfall, 4) && isfinite(out.holding_shortfall_nm),
                      "an f64 output not finite or outside the box");
                if (k < 3 && v >= 2) {
                    float w[3] = {0, 0, 0};
                    w[k] = huge[v];
                    s = hq_allocate(ha, &hover, &w, &out);
                    hq_allocator_last_error(ha, &he);
                    truth(what, s == HQ_STATUS_OK ? he.field == NULL : same_field(he.field, "omega_b"), "a wrong field");
                    truth(what, in_box64(out.thrusts), "thrusts outside the box for a huge rate");
                }
            }
    }
    /* NULL and misaligned pointers: nothing written. */
    float req[4] = {6, 0, 0, 0};
    out = sentinel;
    s = hq_allocate(allocator, NULL, NULL, &out);
    le = last_allocator();
    expect("hq_allocate request NULL", s, &le, HQ_STATUS_BAD_ARGUMENT, "request");
    truth("hq_allocate request NULL", memcmp(&out, &sentinel, sizeof out) == 0, "out written");
    s = hq_allocate(allocator, (const float(*)[4])(bad_storage + 1), NULL, &out);
    le = last_allocator();
    expect("hq_allocate request misaligned", s, &le, HQ_STATUS_BAD_ARGUMENT, "request");
    s = hq_allocate(allocator, &req, (const float(*)[3])(bad_storage + 2), &out);
    le = last_allocator();
    expect("hq_allocate omega_b misaligned", s, &le, HQ_STATUS_BAD_ARGUMENT, "omega_b");
    truth("hq_allocate omega_b misaligned", memcmp(&out, &sentinel, sizeof out) == 0, "out written");
    s = hq_allocate(allocator, &req, NULL, NULL);
    le = last_allocator();
    expect("hq_allocate out NULL", s, &le, HQ_STATUS_BAD_ARGUMENT, "out");
    s = hq_allocate(allocator, &req, NULL, (HqAllocation *)(bad_storage + 4));
    le = last_allocator();
    expect("hq_allocate out misaligned", s, &le, HQ_STATUS_BAD_ARGUMENT, "out");
    s = hq_allocate(allocator, &req, NULL, &out);
    le = last_allocator();
    expect("hq_allocate after the errors", s, &le, HQ_STATUS_OK, NULL);
    end("hq_allocate, hq_allocate64: NaN, inf, huge requests and rates, NULL, misaligned");

    begin();
    float u[4] = {1, 1, 1, 1}, g[4], g0[4] = {-7, -7, -7, -7};
    double u64[4] = {1, 1, 1, 1}, g64[4];
    for (int v = 0; v < 3; v++)
        for (int k = 0; k < 4; k++) {
            char what[96];
            float t[4] = {1, 1, 1, 1};
            t[k] = bad[v];
            memcpy(g, g0, sizeof g);
            snprintf(what, sizeof what, "hq_folding_margins thrusts[%d] = %g", k, (double)bad[v]);
            s = hq_folding_margins(model, 1, &t, NULL, &g);
            le = last_model();
            expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "thrusts");
            truth(what, memcmp(g, g0, sizeof g) == 0, "out written on an error");
            double t64[4] = {1, 1, 1, 1};
            t64[k] = bad[v];
            s = hq_folding_margins64(model64, 1, &t64, NULL, &g64);
            le = last_model64();
            expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "thrusts");
            if (k < 3) {
                float w[3] = {0, 0, 0};
                w[k] = bad[v];
                snprintf(what, sizeof what, "hq_folding_margins omega_b[%d] = %g", k, (double)bad[v]);
                s = hq_folding_margins(model, 1, &u, &w, &g);
                le = last_model();
                expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "omega_b");
                double w64[3] = {0, 0, 0};
                w64[k] = bad[v];
                s = hq_folding_margins64(model64, 1, &u64, &w64, &g64);
                le = last_model64();
                expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "omega_b");
            }
        }
    /* Overflow: finite inputs whose margins are not finite. */
    float w_big[3] = {3e38f, 0, 0}, t_big[4] = {3e38f, 3e38f, 3e38f, 3e38f};
    s = hq_folding_margins(model, 1, &u, &w_big, &g);
    le = last_model();
    expect("hq_folding_margins omega_b = 3e38", s, &le, HQ_STATUS_BAD_ARGUMENT, "omega_b");
    s = hq_folding_margins(model, 1, &t_big, &w_big, &g);
    le = last_model();
    expect("hq_folding_margins thrusts and omega_b = 3e38", s, &le, HQ_STATUS_BAD_ARGUMENT, "omega_b");
    s = hq_folding_margins(model, 1, &t_big, NULL, &g);
    le = last_model();
    truth("hq_folding_margins thrusts = 3e38", s == HQ_STATUS_OK ? (isfinite(g[0]) && isfinite(g[1]) && isfinite(g[2]) && isfinite(g[3]))
                                                                  : same_field(le.field, "thrusts"),
          "OK with margins not finite, or a wrong field");
    double w64_big[3] = {1e200, 0, 0};
    s = hq_folding_margins64(model64, 1, &u64, &w64_big, &g64);
    le = last_model64();
    expect("hq_folding_margins64 omega_b = 1e200", s, &le, HQ_STATUS_BAD_ARGUMENT, "omega_b");
    int configurations2[] = {5, -1, 99};
    for (int i = 0; i < 3; i++) {
        char what[64];
        snprintf(what, sizeof what, "hq_folding_margins configuration = %d", configurations2[i]);
        s = hq_folding_margins(model, configurations2[i], &u, NULL, &g);
        le = last_model();
        expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "configuration");
        s = hq_folding_margins64(model64, configurations2[i], &u64, NULL, &g64);
        le = last_model64();
        expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "configuration");
    }
    {
        HqVehicleParams q2 = P;
        q2.has_payload = 0;
        HqModel *m2;
        hq_model_init(scratch, STORAGE, &q2, 1, &m2, &e);
        s = hq_folding_margins(m2, 4, &u, NULL, &g);
        hq_model_last_error(m2, &le);
        expect("hq_folding_margins payload configuration without payload", s, &le, HQ_STATUS_MISSING_CONFIGURATION,
               "configuration");
    }
    s = hq_folding_margins(model, 1, NULL, NULL, &g);
    le = last_model();
    expect("hq_folding_margins thrusts NULL", s, &le, HQ_STATUS_BAD_ARGUMENT, "thrusts");
    s = hq_folding_margins(model, 1, &u, NULL, NULL);
    le = last_model();
    expect("hq_folding_margins out NULL", s, &le, HQ_STATUS_BAD_ARGUMENT, "out");
    s = hq_folding_margins(model, 1, &u, (const float(*)[3])(bad_storage + 1), &g);
    le = last_model();
    expect("hq_folding_margins omega_b misaligned", s, &le, HQ_STATUS_BAD_ARGUMENT, "omega_b");
    s = hq_folding_margins64(model64, 1, &u64, NULL, (double(*)[4])(bad_storage + 4));
    le = last_model64();
    expect("hq_folding_margins64 out misaligned", s, &le, HQ_STATUS_BAD_ARGUMENT, "out");
    s = hq_folding_margins(model, 1, &u, NULL, &g);
    le = last_model();
    expect("hq_folding_margins after the errors", s, &le, HQ_STATUS_OK, NULL);
    end("hq_folding_margins(64): NaN, inf, overflowing inputs, enums, NULL, misaligned");
}

/* ---------------------------------------------------------------------------------------
 * The flight. */

static void flight_setup(void) {
    begin();
    build();
    HqError e;
    HqFlight *f;
    static double gains[5][3][6];
    for (int c = 0; c < 5; c++)
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 6; j++) gains[c][i][j] = 0.01;
    expect("finite gains", hq_flight_init(scratch, STORAGE, model, &gains, &f, &e), &e, HQ_STATUS_OK, NULL);
    const double bad[] = {NAN, INFINITY, -INFINITY, 1e300};
    for (int v = 0; v < 4; v++) {
        char what[64];
        gains[2][1][3] = bad[v];
        snprintf(what, sizeof what, "gains[2][1][3] = %g", bad[v]);
        expect(what, hq_flight_init(scratch, STORAGE, model, &gains, &f, &e), &e, HQ_STATUS_INVALID_PARAMETER, "gains");
        truth(what, e.configuration == 2 && (isnan(bad[v]) ? isnan(e.value) : e.value == bad[v]),
              "wrong configuration or value");
    }
    gains[2][1][3] = 0.01;
    /* Finite gains so large that the step's torque overflows: the safe thrusts, refused
     * naming the request. */
    static double big[5][3][6];
    for (int c = 0; c < 5; c++)
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 6; j++) big[c][i][j] = 3e38;
    expect("gains 3e38", hq_flight_init(scratch, STORAGE, model, &big, &f, &e), &e, HQ_STATUS_OK, NULL);
    {
        HqVehicleState st = hover_state();
        HqSetpoint sp = hover_setpoint();
        HqControlOutput o;
        st.angular_velocity_b[0] = st.angular_velocity_b[1] = 1.0f;
        HqStatus s = hq_flight_control(f, &st, &sp, &o);
        HqError le;
        hq_flight_last_error(f, &le);
        expect("control with gains 3e38", s, &le, HQ_STATUS_BAD_ARGUMENT, "request");
        truth("control with gains 3e38", in_box(o.thrusts) && o.fault == 5, "not the no-usable-command fault with safe thrusts");
    }
    expect("gains misaligned", hq_flight_init(scratch, STORAGE, model, (const double(*)[5][3][6])(bad_storage + 4), &f, &e), &e,
           HQ_STATUS_BAD_ARGUMENT, "gains");
    expect("storage NULL", hq_flight_init(NULL, STORAGE, model, NULL, &f, &e), &e, HQ_STATUS_BAD_ARGUMENT, "storage");
    expect("storage misaligned", hq_flight_init(scratch + 2, STORAGE - 2, model, NULL, &f, &e), &e, HQ_STATUS_BAD_ARGUMENT,
           "storage");
    expect("size too small", hq_flight_init(scratch, hq_flight_size() - 1, model, NULL, &f, &e), &e, HQ_STATUS_BAD_ARGUMENT,
           "size");
    expect("out NULL", hq_flight_init(scratch, STORAGE, model, NULL, NULL, &e), &e, HQ_STATUS_BAD_ARGUMENT, "out");
    expect("storage = the model's", hq_flight_init(model_storage, STORAGE, model, NULL, &f, &e), &e, HQ_STATUS_BAD_ARGUMENT,
           "storage");
    expect("an f32 flight of an f64 model", hq_flight_init(scratch, STORAGE, (const HqModel *)model64, NULL, &f, &e), &e,
           HQ_STATUS_BAD_HANDLE, "model");
    /* A failed init into a live flight's storage ends that flight. */
    gains[0][0][0] = NAN;
    expect("re-init failing", hq_flight_init(flight_storage, STORAGE, model, &gains, &f, &e), &e, HQ_STATUS_INVALID_PARAMETER,
           "gains");
    HqVehicleState st = hover_state();
    HqSetpoint sp = hover_setpoint();
    HqControlOutput o;
    truth("the flight whose storage a failed init took", hq_flight_control(flight, &st, &sp, &o) == HQ_STATUS_BAD_HANDLE,
          "still accepted");
    end("flight set-up: gains NaN, inf, 1e300, storage, size, NULL, misaligned");
}

static void flight_control(void) {
    begin();
    build();
    HqControlOutput o, sentinel;
    memset(&sentinel, 0x5A, sizeof sentinel);
    struct {
        size_t offset;
        int count;
        const char *field;
    } state_members[] = {
        {offsetof(HqVehicleState, position_e), 3, "state.position_e"},
        {offsetof(HqVehicleState, velocity_e), 3, "state.velocity_e"},
        {offsetof(HqVehicleState, attitude_wxyz), 4, "state.attitude_wxyz"},
        {offsetof(HqVehicleState, angular_velocity_b), 3, "state.angular_velocity_b"},
        {offsetof(HqVehicleState, angular_acceleration_b), 3, "state.angular_acceleration_b"},
    },
      setpoint_members[] = {
          {offsetof(HqSetpoint, position_e), 3, "setpoint.position_e"},
          {offsetof(HqSetpoint, velocity_e), 3, "setpoint.velocity_e"},
          {offsetof(HqSetpoint, acceleration_e), 3, "setpoint.acceleration_e"},
          {offsetof(HqSetpoint, yaw), 1, "setpoint.yaw"},
          {offsetof(HqSetpoint, yaw_rate), 1, "setpoint.yaw_rate"},
          {offsetof(HqSetpoint, yaw_acceleration), 1, "setpoint.yaw_acceleration"},
      };
    const float bad[] = {NAN, INFINITY, -INFINITY};
    HqHingeState hinges = {{0, 0, 0, 0}, {0, 0, 0, 0}};
    for (int with_hinges = 0; with_hinges < 2; with_hinges++)
        for (int v = 0; v < 3; v++) {
            for (int m = 0; m < 5; m++)
                for (int k = 0; k < state_members[m].count; k++) {
                    HqVehicleState st = hover_state();
                    HqSetpoint sp = hover_setpoint();
                    ((float *)((char *)&st + state_members[m].offset))[k] = bad[v];
                    HqStatus s = with_hinges ? hq_flight_control_with_hinges(flight, &st, &sp, &hinges, &o)
                                             : hq_flight_control(flight, &st, &sp, &o);
                    HqError le = last_flight();
                    char what[128];
                    snprintf(what, sizeof what, "control%s %s[%d] = %g", with_hinges ? " with hinges" : "",
                             state_members[m].field, k, (double)bad[v]);
                    expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, state_members[m].field);
                    truth(what, o.fault == 1 && in_box(o.thrusts) && !o.allocated, "not the safe command");
                }
            for (int m = 0; m < 6; m++)
                for (int k = 0; k < setpoint_members[m].count; k++) {
                    HqVehicleState st = hover_state();
                    HqSetpoint sp = hover_setpoint();
                    ((float *)((char *)&sp + setpoint_members[m].offset))[k] = bad[v];
                    HqStatus s = with_hinges ? hq_flight_control_with_hinges(flight, &st, &sp, &hinges, &o)
                                             : hq_flight_control(flight, &st, &sp, &o);
                    HqError le = last_flight();
                    char what[128];
                    snprintf(what, sizeof what, "control%s %s[%d] = %g", with_hinges ? " with hinges" : "",
                             setpoint_members[m].field, k, (double)bad[v]);
                    expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, setpoint_members[m].field);
                    truth(what, o.fault == 2 && in_box(o.thrusts), "not the safe command");
                }
            for (int k = 0; k < 4; k++)
                for (int which = 0; which < 2; which++) {
                    HqVehicleState st = hover_state();
                    HqSetpoint sp = hover_setpoint();
                    HqHingeState h = {{0, 0, 0, 0}, {0, 0, 0, 0}};
                    (which ? h.rate : h.angle)[k] = bad[v];
                    HqStatus s = hq_flight_control_with_hinges(flight, &st, &sp, &h, &o);
                    HqError le = last_flight();
                    char what[128];
                    snprintf(what, sizeof what, "control with hinges %s[%d] = %g", which ? "rate" : "angle", k,
                             (double)bad[v]);
                    expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, which ? "hinges.rate" : "hinges.angle");
                    truth(what, o.fault == 0 && in_box(o.thrusts), "no command without the hinges");
                }
        }
    /* Attitudes that are not unit quaternions. */
    const float quats[][4] = {{0, 0, 0, 0}, {5, 0, 0, 0}, {0.99f, 0, 0, 0}, {1, 1, 1, 1}};
    for (int i = 0; i < 4; i++) {
        HqVehicleState st = hover_state();
        HqSetpoint sp = hover_setpoint();
        memcpy(st.attitude_wxyz, quats[i], sizeof st.attitude_wxyz);
        HqStatus s = hq_flight_control(flight, &st, &sp, &o);
        HqError le = last_flight();
        char what[96];
        snprintf(what, sizeof what, "attitude (%g, %g, %g, %g)", (double)quats[i][0], (double)quats[i][1],
                 (double)quats[i][2], (double)quats[i][3]);
        expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "state.attitude_wxyz");
        truth(what, o.fault == 1 && in_box(o.thrusts), "not the safe command");
    }
    /* Beyond HQ_INPUT_LIMIT (the setpoint's yaw: HQ_YAW_LIMIT_RAD): refused naming the
     * member, the safe command sent. */
    const float huge[] = {3e38f, -3e38f, 1e20f, 1.01e6f};
    for (int v = 0; v < 4; v++) {
        for (int m = 0; m < 5; m++) {
            if (m == 2) continue;
            for (int k = 0; k < state_members[m].count; k++) {
                HqVehicleState st = hover_state();
                HqSetpoint sp = hover_setpoint();
                ((float *)((char *)&st + state_members[m].offset))[k] = huge[v];
                HqStatus s = hq_flight_control(flight, &st, &sp, &o);
                HqError le = last_flight();
                char what[128];
                snprintf(what, sizeof what, "control %s[%d] = %g", state_members[m].field, k, (double)huge[v]);
                expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, state_members[m].field);
                truth(what, le.value == (double)huge[v], "the value is not the entry");
                truth(what, o.fault == 1 && in_box(o.thrusts) && !o.allocated, "not the safe command");
            }
        }
        for (int m = 0; m < 6; m++) {
            HqVehicleState st = hover_state();
            HqSetpoint sp = hover_setpoint();
            float x = m == 3 && v == 3 ? 1000.5f : huge[v];
            ((float *)((char *)&sp + setpoint_members[m].offset))[0] = x;
            HqStatus s = hq_flight_control(flight, &st, &sp, &o);
            HqError le = last_flight();
            char what[128];
            snprintf(what, sizeof what, "control %s[0] = %g", setpoint_members[m].field, (double)x);
            expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, setpoint_members[m].field);
            truth(what, o.fault == 2 && in_box(o.thrusts), "not the safe command");
        }
        for (int which = 0; which < 2; which++) {
            HqVehicleState st = hover_state();
            HqSetpoint sp = hover_setpoint();
            HqHingeState h = {{0, 0, 0, 0}, {0, 0, 0, 0}};
            (which ? h.rate : h.angle)[1] = huge[v];
            HqStatus s = hq_flight_control_with_hinges(flight, &st, &sp, &h, &o);
            HqError le = last_flight();
            char what[128];
            snprintf(what, sizeof what, "control with hinges %s[1] = %g", which ? "rate" : "angle", (double)huge[v]);
            expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, which ? "hinges.rate" : "hinges.angle");
            truth(what, o.fault == 0 && in_box(o.thrusts), "no command without the hinges");
        }
    }
    /* During a two-arms unfold (where the hinges are used), refused hinges are not used:
     * the step equals that of a twin flight that measures none. */
    for (int v = 0; v < 3; v++)
        for (int which = 0; which < 2; which++) {
            HqError e;
            HqFlight *twin;
            build();
            hq_flight_init(scratch, STORAGE, model, NULL, &twin, &e);
            HqFlight *both[2] = {flight, twin};
            for (int i = 0; i < 2; i++) {
                hq_flight_fold_two_arms(both[i], 1, 0.3f, 0.3f);
                hq_flight_complete(both[i]);
                hq_flight_unfold_two_arms(both[i], 0.3f, 0.3f);
            }
            HqVehicleState st = hover_state();
            HqSetpoint sp = hover_setpoint();
            HqHingeState h = {{0, 1.2f, 0, 1.2f}, {0, -20, 0, -20}};
            (which ? h.rate : h.angle)[3] = bad[v];
            HqControlOutput plain;
            HqStatus s = hq_flight_control_with_hinges(flight, &st, &sp, &h, &o);
            HqError le = last_flight();
            hq_flight_control(twin, &st, &sp, &plain);
            char what[128];
            snprintf(what, sizeof what, "unfolding, hinges %s[3] = %g", which ? "rate" : "angle", (double)bad[v]);
            expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, which ? "hinges.rate" : "hinges.angle");
            truth(what, strcmp(name_of_state(), "unfolding_two_arms_24") == 0, "not unfolding");
            truth(what, in_box(o.thrusts) && memcmp(o.thrusts, plain.thrusts, sizeof o.thrusts) == 0,
                  "not the step without measured hinges");
        }
    end("control: NaN, inf, beyond-limit state, setpoint, hinges; quaternions");

    /* Every entry at its limit at once, in every state the flight can be in (and through
     * every transition): the cascade does not overflow, the step is a finite command. */
    /* Pass 0: every entry at the core's physical limit (InputLimits::default(): position
     * 1e4 m, velocity and acceleration 100, body rate 100 rad/s, angular acceleration 1e5,
     * yaw rate 50, yaw acceleration 1e3, hinge rate 500): a finite command, no fault.
     * Pass 1: every entry at HQ_INPUT_LIMIT, beyond them: the implausible-state fault
     * (fault 3), the error naming the first member, the safe thrusts. */
    begin();
    for (int pass = 0; pass < 2; pass++)
    for (int sign = -1; sign <= 1; sign += 2) {
        HqVehicleState st = hover_state();
        HqSetpoint sp = hover_setpoint();
        float L = sign * HQ_INPUT_LIMIT;
        float pos = pass ? L : sign * 1e4f, vel = pass ? L : sign * 100.0f, rate = pass ? L : sign * 100.0f;
        float angacc = pass ? L : sign * 1e5f;
        for (int i = 0; i < 3; i++) {
            st.position_e[i] = pos;
            st.velocity_e[i] = vel;
            st.angular_velocity_b[i] = rate;
            st.angular_acceleration_b[i] = angacc;
            sp.position_e[i] = -pos;
            sp.velocity_e[i] = sp.acceleration_e[i] = -vel;
        }
        sp.yaw = sign * HQ_YAW_LIMIT_RAD;
        sp.yaw_rate = pass ? L : sign * 50.0f;
        sp.yaw_acceleration = pass ? L : sign * 1e3f;
        float hr = pass ? L : sign * 500.0f;
        HqHingeState h = {{hr, hr, hr, hr}, {hr, hr, hr, hr}};
        const char *script[] = {"unfolded", "fold_two_arms", "complete", "unfold_two_arms", "complete_rebased",
                                "begin_fold_four", "advance", "begin_unfold_four", "complete", "land", "take_off"};
        build();
        for (size_t i = 0; i < sizeof script / sizeof script[0]; i++) {
            const char *t = script[i];
            HqStatus ts = HQ_STATUS_OK;
            if (strcmp(t, "fold_two_arms") == 0) ts = hq_flight_fold_two_arms(flight, 1, sp.yaw, -sp.yaw);
            if (strcmp(t, "complete") == 0) ts = hq_flight_complete(flight);
            if (strcmp(t, "unfold_two_arms") == 0) ts = hq_flight_unfold_two_arms(flight, sp.yaw, -sp.yaw);
            if (strcmp(t, "complete_rebased") == 0) ts = hq_flight_complete_rebased(flight, -sp.yaw, sp.yaw);
            if (strcmp(t, "begin_fold_four") == 0) ts = hq_flight_begin_fold_four(flight);
            if (strcmp(t, "advance") == 0) ts = hq_flight_advance(flight, 1e30f);
            if (strcmp(t, "begin_unfold_four") == 0) ts = hq_flight_begin_unfold_four(flight);
            if (strcmp(t, "land") == 0) ts = hq_flight_land(flight);
            if (strcmp(t, "take_off") == 0) ts = hq_flight_take_off(flight);
            char what[128];
            snprintf(what, sizeof what, "every input at %s %+g after %s (%s)", pass ? "HQ_INPUT_LIMIT" : "the core's limits",
                     (double)sign, t, name_of_state());
            truth(what, ts == HQ_STATUS_OK, "the transition failed");
            for (int hinged = 0; hinged < 2; hinged++) {
                HqStatus s = hinged ? hq_flight_control_with_hinges(flight, &st, &sp, &h, &o)
                                    : hq_flight_control(flight, &st, &sp, &o);
                HqError le = last_flight();
                int finite = 1;
                for (int k = 0; k < 4; k++) finite &= isfinite(o.request[k]) && isfinite(o.speeds[k]);
                /* A four-arms change flies open loop and a landed vehicle idles (no state is
                 * read): nothing to refuse. */
                int open_loop = strstr(name_of_state(), "ing_four_arms") != NULL || strcmp(name_of_state(), "landed") == 0;
                if (pass && !open_loop) {
                    expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "state.position_e");
                    truth(what, o.fault == 3 && in_box(o.thrusts), "not the implausible-state fault with safe thrusts");
                } else {
                    expect(what, s, &le, HQ_STATUS_OK, NULL);
                    truth(what, o.fault == 0 && finite && in_box(o.thrusts), "a fault or an output not finite");
                }
            }
        }
    }
    end("control: every input at the core's limits at once (and beyond them: a fault), in every state");

    begin();
    /* NULL and misaligned pointers: nothing written. */
    HqVehicleState st = hover_state();
    HqSetpoint sp = hover_setpoint();
    struct {
        const char *what, *field;
        int call;
    } nulls[] = {{"state NULL", "state", 0},     {"setpoint NULL", "setpoint", 1},  {"out NULL", "out", 2},
                 {"hinges NULL", "hinges", 3},   {"state misaligned", "state", 4},  {"out misaligned", "out", 5},
                 {"hinges misaligned", "hinges", 6}};
    for (size_t i = 0; i < sizeof nulls / sizeof nulls[0]; i++) {
        o = sentinel;
        HqStatus s = HQ_STATUS_OK;
        switch (nulls[i].call) {
        case 0: s = hq_flight_control(flight, NULL, &sp, &o); break;
        case 1: s = hq_flight_control(flight, &st, NULL, &o); break;
        case 2: s = hq_flight_control(flight, &st, &sp, NULL); break;
        case 3: s = hq_flight_control_with_hinges(flight, &st, &sp, NULL, &o); break;
        case 4: s = hq_flight_control(flight, (const HqVehicleState *)(bad_storage + 1), &sp, &o); break;
        case 5: s = hq_flight_control(flight, &st, &sp, (HqControlOutput *)(bad_storage + 2)); break;
        case 6: s = hq_flight_control_with_hinges(flight, &st, &sp, (const HqHingeState *)(bad_storage + 3), &o); break;
        }
        HqError le = last_flight();
        expect(nulls[i].what, s, &le, HQ_STATUS_BAD_ARGUMENT, nulls[i].field);
        truth(nulls[i].what, memcmp(&o, &sentinel, sizeof o) == 0, "out written");
    }
    HqStatus s = hq_flight_control(flight, &st, &sp, &o);
    HqError le = last_flight();
    expect("control after the errors", s, &le, HQ_STATUS_OK, NULL);
    truth("control after the errors", o.fault == 0 && o.allocated && in_box(o.thrusts), "not flying");
    end("control: NULL and misaligned pointers");
}

/* One control step from hover: a finite request and no fault (attitude control is on). */
static int flies(void) {
    HqVehicleState st = hover_state();
    HqSetpoint sp = hover_setpoint();
    HqControlOutput o;
    HqStatus s = hq_flight_control(flight, &st, &sp, &o);
    int finite = 1;
    for (int i = 0; i < 4; i++) finite &= isfinite(o.request[i]);
    return s == HQ_STATUS_OK && o.fault == 0 && finite && in_box(o.thrusts);
}

static void transitions(void) {
    begin();
    const float bad[] = {NAN, INFINITY, -INFINITY, 3e38f, -3e38f, 1001.0f};
    char what[128];
    for (int v = 0; v < 6; v++)
        for (int which = 0; which < 2; which++) {
            const char *field = which ? "setpoint_yaw" : "current_yaw";
            float y = which ? 0.3f : bad[v], sy = which ? bad[v] : 0.3f;
            /* Unfolded: the fold is refused, the state unchanged. */
            build();
            HqStatus s = hq_flight_fold_two_arms(flight, HQ_CONFIGURATION_TWO_ARMS_FOLDED24, y, sy);
            HqError le = last_flight();
            snprintf(what, sizeof what, "fold_two_arms %s = %g", field, (double)bad[v]);
            expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, field);
            truth(what, strcmp(name_of_state(), "unfolded") == 0 && flies(), "the state changed or does not fly");
            truth(what, isnan(bad[v]) ? isnan(le.value) : le.value == (double)bad[v], "the value is not the yaw");
            /* Folding: complete_rebased is refused, still folding. */
            hq_flight_fold_two_arms(flight, HQ_CONFIGURATION_TWO_ARMS_FOLDED24, 0.3f, 0.3f);
            s = hq_flight_complete_rebased(flight, y, sy);
            le = last_flight();
            snprintf(what, sizeof what, "complete_rebased %s = %g", field, (double)bad[v]);
            expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, field);
            truth(what, strcmp(name_of_state(), "folding_two_arms_24") == 0 && flies(), "the state changed or does not fly");
            /* Two arms folded: the unfold is refused, still folded. */
            hq_flight_complete(flight);
            s = hq_flight_unfold_two_arms(flight, y, sy);
            le = last_flight();
            snprintf(what, sizeof what, "unfold_two_arms %s = %g", field, (double)bad[v]);
            expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, field);
            truth(what, strcmp(name_of_state(), "two_arms_folded_24") == 0 && flies(), "the state changed or does not fly");
        }
    /* Within the limit: accepted, and the flight keeps attitude control. */
    build();
    truth("fold_two_arms yaw = 999", hq_flight_fold_two_arms(flight, 1, 999.0f, -999.0f) == HQ_STATUS_OK && flies(),
          "a yaw within the limit was refused or left the flight without control");
    int configurations[] = {HQ_CONFIGURATION_UNFOLDED, HQ_CONFIGURATION_FOUR_ARMS_FOLDED,
                            HQ_CONFIGURATION_TWO_ARMS_FOLDED24_PAYLOAD, 5, -1};
    for (int i = 0; i < 5; i++) {
        build();
        HqStatus s = hq_flight_fold_two_arms(flight, configurations[i], 0.3f, 0.3f);
        HqError le = last_flight();
        snprintf(what, sizeof what, "fold_two_arms configuration = %d", configurations[i]);
        expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "configuration");
        truth(what, strcmp(name_of_state(), "unfolded") == 0, "the state changed");
    }
    const float dts[] = {NAN, INFINITY, -INFINITY, -1.0f, -1e-30f};
    for (int i = 0; i < 5; i++) {
        build();
        hq_flight_begin_fold_four(flight);
        HqStatus s = hq_flight_advance(flight, dts[i]);
        HqError le = last_flight();
        snprintf(what, sizeof what, "advance dt = %g", (double)dts[i]);
        expect(what, s, &le, HQ_STATUS_BAD_ARGUMENT, "dt");
        truth(what, strcmp(name_of_state(), "folding_four_arms") == 0, "the state changed");
        truth(what, hq_flight_advance(flight, 1e30f) == HQ_STATUS_OK && strcmp(name_of_state(), "four_arms_folded") == 0,
              "a huge finite step did not complete the change");
    }
    end("transitions: NaN, inf, huge yaw; configurations; dt");

    begin();
    /* Every illegal transition names itself; the state stays. */
    build();
    const char *unfolded_illegal[] = {"complete", "complete_rebased", "unfold_two_arms", "begin_unfold_four", "take_off", "grasp"};
    for (int i = 0; i < 6; i++) {
        HqStatus s = HQ_STATUS_OK;
        switch (i) {
        case 0: s = hq_flight_complete(flight); break;
        case 1: s = hq_flight_complete_rebased(flight, 0, 0); break;
        case 2: s = hq_flight_unfold_two_arms(flight, 0, 0); break;
        case 3: s = hq_flight_begin_unfold_four(flight); break;
        case 4: s = hq_flight_take_off(flight); break;
        case 5: s = hq_flight_grasp(flight); break;
        }
        HqError le = last_flight();
        snprintf(what, sizeof what, "%s when unfolded", unfolded_illegal[i]);
        expect(what, s, &le, HQ_STATUS_ILLEGAL_TRANSITION, unfolded_illegal[i]);
        truth(what, strcmp(name_of_state(), "unfolded") == 0 && flies(), "the state changed");
    }
    hq_flight_fold_two_arms(flight, 1, 0, 0);
    hq_flight_complete(flight);
    const char *folded_illegal[] = {"fold_two_arms", "begin_fold_four", "land", "advance (no effect)"};
    for (int i = 0; i < 3; i++) {
        HqStatus s = i == 0 ? hq_flight_fold_two_arms(flight, 2, 0, 0) : i == 1 ? hq_flight_begin_fold_four(flight) : hq_flight_land(flight);
        HqError le = last_flight();
        snprintf(what, sizeof what, "%s when two arms are folded", folded_illegal[i]);
        expect(what, s, &le, HQ_STATUS_ILLEGAL_TRANSITION, folded_illegal[i]);
        truth(what, strcmp(name_of_state(), "two_arms_folded_24") == 0 && flies(), "the state changed");
    }
    /* Landed without a payload: no grasp. */
    {
        HqVehicleParams q = P;
        q.has_payload = 0;
        HqError e;
        HqModel *m;
        HqFlight *f;
        hq_model_init(scratch, STORAGE, &q, 1, &m, &e);
        hq_flight_init(flight_storage, STORAGE, m, NULL, &f, &e);
        flight = f;
        hq_flight_land(flight);
        HqStatus s = hq_flight_grasp(flight);
        HqError le = last_flight();
        expect("grasp without a payload", s, &le, HQ_STATUS_ILLEGAL_TRANSITION, "grasp");
        truth("grasp without a payload", strcmp(name_of_state(), "landed") == 0, "the state changed");
        s = hq_flight_take_off(flight);
        le = last_flight();
        expect("take_off after the refusal", s, &le, HQ_STATUS_OK, NULL);
    }
    /* The name and configuration getters. */
    build();
    char b[4] = {'X', 'X', 'X', 'X'};
    truth("state_name length only", hq_flight_state_name(flight, NULL, 99) == 8, "wrong length");
    truth("state_name truncated", hq_flight_state_name(flight, b, 3) == 8 && strcmp(b, "un") == 0, "not truncated");
    truth("state_name capacity 0", hq_flight_state_name(flight, b, 0) == 8 && b[0] == 'u', "written with capacity 0");
    truth("configuration", hq_flight_configuration(flight) == 0, "not unfolded");
    hq_flight_begin_fold_four(flight);
    truth("configuration during a change", hq_flight_configuration(flight) == -1, "not -1");
    end("illegal transitions name themselves; getters");
}

/* The on-board attitude LQR (hq_attitude_gains): the unfolded vehicle's gains against the
   generated constants (faer), and its argument checks; nothing written on an error. */
static void attitude_gains(void) {
    begin();
    build();
    float k[3][6];
    HqError le;
    HqStatus s = hq_attitude_gains(model, HQ_CONFIGURATION_UNFOLDED, &k);
    le = last_model();
    expect("hq_attitude_gains unfolded", s, &le, HQ_STATUS_OK, NULL);
    /* K[0][0] = 0.918173625185282, K[2][5] = 0.031993638753975005 (faer, f64). */
    truth("hq_attitude_gains K[0][0]", fabsf(k[0][0] - 0.918173625f) <= 1e-4f * 0.918f, "not faer's gain");
    truth("hq_attitude_gains K[2][5]", fabsf(k[2][5] - 0.0319936388f) <= 1e-4f * 0.032f, "not faer's gain");
    k[0][0] = -7;
    s = hq_attitude_gains(model, 5, &k);
    le = last_model();
    expect("hq_attitude_gains configuration 5", s, &le, HQ_STATUS_BAD_ARGUMENT, "configuration");
    truth("hq_attitude_gains configuration 5", k[0][0] == -7, "out was written");
    s = hq_attitude_gains(model, HQ_CONFIGURATION_UNFOLDED, NULL);
    le = last_model();
    expect("hq_attitude_gains out NULL", s, &le, HQ_STATUS_BAD_ARGUMENT, "out");
    truth("hq_attitude_gains NULL model", hq_attitude_gains(NULL, 0, &k) == HQ_STATUS_BAD_HANDLE, "not a bad handle");
    truth("hq_attitude_gains f64 model", hq_attitude_gains((const HqModel *)model64, 0, &k) == HQ_STATUS_BAD_HANDLE,
          "not a bad handle");
    truth("hq_attitude_gains after the errors", k[0][0] == -7, "out was written");
    end("on-board attitude gains");
}

int main(void) {
    if (hq_params_experimental(&P) != HQ_STATUS_OK) return 2;
    if (hq_model_size() > STORAGE / 2 || hq_model64_size() > STORAGE / 2 || hq_allocator_size() > STORAGE / 2 ||
        hq_allocator64_size() > STORAGE / 2 || hq_flight_size() > STORAGE / 2 || hq_flight_align() > 64 ||
        hq_model_align() > 64 || hq_allocator64_align() > 64) {
        fprintf(stderr, "storage too small\n");
        return 2;
    }
    bad_handles();
    vehicle_parameters();
    inertia_findings();
    allocators();
    flight_setup();
    flight_control();
    transitions();
    attitude_gains();
    printf("%d checks, %d failed\n", checks, failures);
    return failures ? 1 : 0;
}
