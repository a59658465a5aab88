/*
 * Calls every function of the mdbc_isph C interface, with bad input wherever it applies: a NULL
 * handle, a NULL buffer or output, a buffer too short, NaN, infinite or negative arguments and
 * parameters, enum and flag integers with no meaning, a wall id that does not exist, a wall id
 * used twice, a geometry the constructor rejects, a solver used before its geometry is set and a
 * geometry set twice. Each failing call must give its documented
 * status and leave a non-empty message on the thread (and, for a call on a live handle, on the
 * handle); after the bad calls the handles must still work (a wall is added, a step succeeds).
 *
 * The geometry is a small tank: a fixed floor and right wall (id 1) and a piston paddle with
 * prescribed motion (id 2) at x = 0, holding 0.4 m x 0.1 m of water at dx = 0.02 m.
 *
 * Exits 0 when every check holds; otherwise prints the first failed check and exits 1.
 * Writes (and removes) a file api_test.vtp in the working directory.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mdbc_isph.h"

#define TANK_ID 1
#define PADDLE_ID 2
#define MISSING_ID 9

static int checks = 0;

/* Stops at the first failed check. */
static void check_at(int ok, const char *what, int line) {
    ++checks;
    if (!ok) {
        fprintf(stderr, "api_test: line %d: check failed: %s\n", line, what);
        exit(1);
    }
}
#define CHECK(cond) check_at((cond) ? 1 : 0, #cond, __LINE__)

/* Whether this thread's last error message is non-empty. */
static int thread_message_set(void) {
    char buf[512];
    size_t len = 0;
    MdbcStatus s = mdbc_last_error_message(buf, sizeof buf, &len);
    return (s == MDBC_STATUS_OK || s == MDBC_STATUS_BUFFER_TOO_SMALL) && len > 0 &&
           strlen(buf) > 0;
}

/* Whether the thread's last error message contains `needle`. */
static int thread_message_contains(const char *needle) {
    char buf[512];
    size_t len = 0;
    mdbc_last_error_message(buf, sizeof buf, &len);
    return strstr(buf, needle) != NULL;
}

static int solver_message_set(const MdbcSolver *s) {
    char buf[512];
    size_t len = 0;
    MdbcStatus st = mdbc_solver_last_error(s, buf, sizeof buf, &len);
    return (st == MDBC_STATUS_OK || st == MDBC_STATUS_BUFFER_TOO_SMALL) && len > 0;
}

static int geometry_message_set(const MdbcGeometry *g) {
    char buf[512];
    size_t len = 0;
    MdbcStatus st = mdbc_geometry_last_error(g, buf, sizeof buf, &len);
    return (st == MDBC_STATUS_OK || st == MDBC_STATUS_BUFFER_TOO_SMALL) && len > 0;
}

/* Checks a call's status; on failure also that the thread's message is set. */
static void expect_at(MdbcStatus got, MdbcStatus want, const char *call, int line) {
    ++checks;
    if (got != want) {
        char buf[512];
        size_t len = 0;
        mdbc_last_error_message(buf, sizeof buf, &len);
        fprintf(stderr, "api_test: line %d: %s gave %s, expected %s (%s)\n", line, call,
                mdbc_status_name(got), mdbc_status_name(want), buf);
        exit(1);
    }
    if (want != MDBC_STATUS_OK && !thread_message_set()) {
        fprintf(stderr, "api_test: line %d: %s failed with no message\n", line, call);
        exit(1);
    }
}
#define EXPECT(call, want) expect_at((call), (want), #call, __LINE__)
/* The same, and the message is on the solver handle too. */
#define EXPECT_S(s, call, want)                                                                   \
    do {                                                                                          \
        EXPECT(call, want);                                                                       \
        CHECK(solver_message_set(s));                                                             \
    } while (0)
#define EXPECT_G(g, call, want)                                                                   \
    do {                                                                                          \
        EXPECT(call, want);                                                                       \
        CHECK(geometry_message_set(g));                                                           \
    } while (0)

static void test_version_and_sizes(void) {
    uint32_t major = 99, minor = 99, patch = 99;
    char expected[64];
    EXPECT(mdbc_version(&major, &minor, &patch), MDBC_STATUS_OK);
    CHECK(major == MDBC_ISPH_VERSION_MAJOR && minor == MDBC_ISPH_VERSION_MINOR &&
          patch == MDBC_ISPH_VERSION_PATCH);
    EXPECT(mdbc_version(NULL, &minor, &patch), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_version(&major, NULL, &patch), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_version(&major, &minor, NULL), MDBC_STATUS_NULL_POINTER);
    CHECK(mdbc_version_string() != NULL);
    CHECK(strcmp(mdbc_version_string(), MDBC_ISPH_VERSION) == 0);
    snprintf(expected, sizeof expected, "%u.%u.%u", (unsigned)major, (unsigned)minor,
             (unsigned)patch);
    CHECK(strcmp(mdbc_version_string(), expected) == 0);
    CHECK(mdbc_step_report_size() == sizeof(MdbcStepReport));
    {
        /* 1 with glibc's malloc; 0 where another allocator answers (the sanitisers' builds of
           this test replace malloc, and glibc's mallopt with it). */
        int32_t mapped = mdbc_map_large_allocations();
        CHECK(mapped == 0 || mapped == 1);
    }
    CHECK(mdbc_params_size() == sizeof(MdbcParams));
}

static void test_status_names(void) {
    CHECK(strcmp(mdbc_status_name(MDBC_STATUS_OK), "MDBC_STATUS_OK") == 0);
    CHECK(strcmp(mdbc_status_name(MDBC_STATUS_NULL_POINTER), "MDBC_STATUS_NULL_POINTER") == 0);
    CHECK(strcmp(mdbc_status_name(MDBC_STATUS_IO_ERROR), "MDBC_STATUS_IO_ERROR") == 0);
    CHECK(strcmp(mdbc_status_name(MDBC_STATUS_NO_GEOMETRY), "MDBC_STATUS_NO_GEOMETRY") == 0);
    CHECK(strcmp(mdbc_status_name(MDBC_STATUS_GEOMETRY_ALREADY_SET),
                 "MDBC_STATUS_GEOMETRY_ALREADY_SET") == 0);
    CHECK(strcmp(mdbc_status_name(-1), "MDBC_STATUS_UNKNOWN") == 0);
    CHECK(strcmp(mdbc_status_name(1000), "MDBC_STATUS_UNKNOWN") == 0);
    CHECK(strcmp(mdbc_status_name(INT32_MIN), "MDBC_STATUS_UNKNOWN") == 0);
}

/* The thread's message: NULL buffers, lengths, truncation; reading never changes it. */
static void test_last_error_message(void) {
    char small[4], big[512];
    size_t len = 0, full = 0;
    EXPECT(mdbc_params_init(NULL), MDBC_STATUS_NULL_POINTER);
    CHECK(mdbc_last_error_message(NULL, 0, &full) == MDBC_STATUS_BUFFER_TOO_SMALL);
    CHECK(full > 0);
    CHECK(mdbc_last_error_message(NULL, 0, NULL) == MDBC_STATUS_NULL_POINTER);
    CHECK(mdbc_last_error_message(NULL, 8, &len) == MDBC_STATUS_NULL_POINTER);
    CHECK(mdbc_last_error_message(big, sizeof big, NULL) == MDBC_STATUS_NULL_POINTER);
    CHECK(mdbc_last_error_message(small, sizeof small, &len) == MDBC_STATUS_BUFFER_TOO_SMALL);
    CHECK(len == full && strlen(small) == sizeof small - 1);
    CHECK(mdbc_last_error_message(big, sizeof big, &len) == MDBC_STATUS_OK);
    CHECK(len == full && strlen(big) == full);
    CHECK(thread_message_contains("params_out"));
}

static void test_params(MdbcParams *p) {
    EXPECT(mdbc_params_init(NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_params_init(p), MDBC_STATUS_OK);
    CHECK(p->dx == 0.01 && p->rho == 1000.0 && p->gravity_y == -9.81);
    CHECK(p->time_stepping == MDBC_TIME_STEPPING_ADAPTIVE);
    CHECK(p->ppe_preconditioner == MDBC_PRECONDITIONER_ILU0);
    p->dx = 0.02;
}

/* Bad calls on the geometry functions, on a scratch handle; returns a good tank geometry. */
static MdbcGeometry *test_geometry(void) {
    MdbcGeometry *g = NULL;
    const double tank[] = {0.0, 0.0, 0.4, 0.0, 0.4, 0.3};
    const double paddle[] = {0.0, 0.3, 0.0, 0.0};
    const double nan_pts[] = {0.0, NAN, 0.4, 0.0};
    const double inf_pts[] = {0.0, 0.0, INFINITY, 0.0};
    const double poly[] = {0.1, 0.02, 0.2, 0.02, 0.2, 0.08, 0.1, 0.08};
    const double nan_poly[] = {0.1, 0.02, NAN, 0.02, 0.2, 0.08};
    const double one[] = {0.2, 0.05};
    const double nan_one[] = {NAN, 0.05};
    const double dpos[] = {0.2, -0.01}, dnrm[] = {0.0, 1.0}, dd[] = {0.01};
    const double nan_d[] = {NAN}, nan_nrm[] = {NAN, 1.0};
    char small[4];
    size_t len = 0;

    EXPECT(mdbc_geometry_new(NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_geometry_new(&g), MDBC_STATUS_OK);
    CHECK(g != NULL);
    /* A fresh handle has an empty message. */
    CHECK(mdbc_geometry_last_error(g, NULL, 0, &len) == MDBC_STATUS_BUFFER_TOO_SMALL);
    CHECK(len == 0);

    /* NULL handle, NULL points, NaN and infinite points, enums and flags out of range. */
    EXPECT(mdbc_geometry_add_wall(NULL, tank, 3, 0, 0, 0, 0, TANK_ID),
           MDBC_STATUS_NULL_POINTER);
    EXPECT_G(g, mdbc_geometry_add_wall(g, NULL, 3, 0, 0, 0, 0, TANK_ID),
             MDBC_STATUS_NULL_POINTER);
    EXPECT_G(g, mdbc_geometry_add_wall(g, nan_pts, 2, 0, 0, 0, 0, TANK_ID),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_G(g, mdbc_geometry_add_wall(g, inf_pts, 2, 0, 0, 0, 0, TANK_ID),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_G(g, mdbc_geometry_add_wall(g, tank, SIZE_MAX, 0, 0, 0, 0, TANK_ID),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_G(g, mdbc_geometry_add_wall(g, tank, 3, 2, 0, 0, 0, TANK_ID),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_G(g, mdbc_geometry_add_wall(g, tank, 3, 0, 2, 0, 0, TANK_ID),
             MDBC_STATUS_INVALID_ARGUMENT);
    CHECK(thread_message_contains("fluid_side"));
    EXPECT_G(g, mdbc_geometry_add_wall(g, tank, 3, 0, -1, 0, 0, TANK_ID),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_G(g, mdbc_geometry_add_wall(g, tank, 3, 0, 0, 5, 0, TANK_ID),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_G(g, mdbc_geometry_add_wall(g, tank, 3, 0, 0, 0, 7, TANK_ID),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_G(g, mdbc_geometry_add_wall(g, tank, 3, 0, 0, 0, 0, -3),
             MDBC_STATUS_INVALID_ARGUMENT);
    /* The handle still works: a good wall; the same id again is a geometry error. */
    EXPECT(mdbc_geometry_add_wall(g, tank, 3, 0, MDBC_FLUID_SIDE_LEFT, MDBC_WALL_CONDITION_NO_SLIP,
                                  MDBC_WALL_MOTION_FIXED, TANK_ID),
           MDBC_STATUS_OK);
    EXPECT_G(g, mdbc_geometry_add_wall(g, paddle, 2, 0, 0, 0, 1, TANK_ID),
             MDBC_STATUS_GEOMETRY_ERROR);

    /* Fluid rectangles, polygons and particles. */
    EXPECT(mdbc_geometry_add_fluid_rectangle(NULL, 0.0, 0.0, 0.4, 0.1), MDBC_STATUS_NULL_POINTER);
    EXPECT_G(g, mdbc_geometry_add_fluid_rectangle(g, NAN, 0.0, 0.4, 0.1),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_G(g, mdbc_geometry_add_fluid_rectangle(g, 0.0, 0.0, 0.4, -INFINITY),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_geometry_add_fluid_polygon(NULL, poly, 4), MDBC_STATUS_NULL_POINTER);
    EXPECT_G(g, mdbc_geometry_add_fluid_polygon(g, NULL, 4), MDBC_STATUS_NULL_POINTER);
    EXPECT_G(g, mdbc_geometry_add_fluid_polygon(g, nan_poly, 3), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_G(g, mdbc_geometry_add_fluid_polygon(g, poly, SIZE_MAX), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_geometry_add_fluid_polygon(g, poly, 4), MDBC_STATUS_OK);
    EXPECT(mdbc_geometry_add_fluid_particles(NULL, one, 1), MDBC_STATUS_NULL_POINTER);
    EXPECT_G(g, mdbc_geometry_add_fluid_particles(g, NULL, 1), MDBC_STATUS_NULL_POINTER);
    EXPECT_G(g, mdbc_geometry_add_fluid_particles(g, nan_one, 1), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_geometry_add_fluid_particles(g, NULL, 0), MDBC_STATUS_OK);

    /* Dummies: NULL arrays, NaN values, a wall that does not exist. */
    EXPECT(mdbc_geometry_add_dummy_particles(NULL, dpos, dnrm, dd, 1, TANK_ID),
           MDBC_STATUS_NULL_POINTER);
    EXPECT_G(g, mdbc_geometry_add_dummy_particles(g, NULL, dnrm, dd, 1, TANK_ID),
             MDBC_STATUS_NULL_POINTER);
    EXPECT_G(g, mdbc_geometry_add_dummy_particles(g, dpos, NULL, dd, 1, TANK_ID),
             MDBC_STATUS_NULL_POINTER);
    EXPECT_G(g, mdbc_geometry_add_dummy_particles(g, dpos, dnrm, NULL, 1, TANK_ID),
             MDBC_STATUS_NULL_POINTER);
    EXPECT_G(g, mdbc_geometry_add_dummy_particles(g, dpos, dnrm, nan_d, 1, TANK_ID),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_G(g, mdbc_geometry_add_dummy_particles(g, dpos, nan_nrm, dd, 1, TANK_ID),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_G(g, mdbc_geometry_add_dummy_particles(g, dpos, dnrm, dd, 1, MISSING_ID),
             MDBC_STATUS_UNKNOWN_WALL);
    CHECK(thread_message_contains("9"));

    /* The geometry's message: NULL handle, NULL length, short buffer. */
    CHECK(mdbc_geometry_last_error(NULL, small, sizeof small, &len) == MDBC_STATUS_NULL_POINTER);
    CHECK(mdbc_geometry_last_error(g, small, sizeof small, NULL) == MDBC_STATUS_NULL_POINTER);
    CHECK(mdbc_geometry_last_error(g, NULL, 4, &len) == MDBC_STATUS_NULL_POINTER);
    CHECK(mdbc_geometry_last_error(g, small, sizeof small, &len) == MDBC_STATUS_BUFFER_TOO_SMALL);
    CHECK(len > sizeof small && strlen(small) == sizeof small - 1);
    mdbc_geometry_free(g);
    mdbc_geometry_free(NULL);

    /* The good geometry. */
    g = NULL;
    EXPECT(mdbc_geometry_new(&g), MDBC_STATUS_OK);
    EXPECT(mdbc_geometry_add_wall(g, tank, 3, 0, MDBC_FLUID_SIDE_LEFT, MDBC_WALL_CONDITION_NO_SLIP,
                                  MDBC_WALL_MOTION_FIXED, TANK_ID),
           MDBC_STATUS_OK);
    EXPECT(mdbc_geometry_add_wall(g, paddle, 2, 0, MDBC_FLUID_SIDE_LEFT,
                                  MDBC_WALL_CONDITION_FREE_SLIP, MDBC_WALL_MOTION_PRESCRIBED,
                                  PADDLE_ID),
           MDBC_STATUS_OK);
    return g;
}

/* Bad parameters and geometries for the constructor; returns a working solver. */
static MdbcSolver *test_constructor(const MdbcParams *good, MdbcGeometry *g) {
    MdbcSolver *s = NULL;
    MdbcParams p;
    MdbcGeometry *outside = NULL;
    const double tank[] = {0.0, 0.0, 0.4, 0.0, 0.4, 0.3};

    EXPECT(mdbc_solver_new(NULL, g, &s), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_solver_new(good, NULL, &s), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_solver_new(good, g, NULL), MDBC_STATUS_NULL_POINTER);
    /* No fluid yet. */
    s = (MdbcSolver *)&p; /* a stale value the failed constructor must overwrite with NULL */
    EXPECT(mdbc_solver_new(good, g, &s), MDBC_STATUS_NO_FLUID);
    CHECK(s == NULL);

    EXPECT(mdbc_geometry_add_fluid_rectangle(g, 0.0, 0.0, 0.4, 0.1), MDBC_STATUS_OK);

#define BAD_PARAM(field, value, want)                                                             \
    do {                                                                                          \
        p = *good;                                                                                \
        p.field = (value);                                                                        \
        EXPECT(mdbc_solver_new(&p, g, &s), want);                                                 \
        CHECK(s == NULL);                                                                         \
        CHECK(thread_message_contains(#field));                                                   \
    } while (0)
    BAD_PARAM(dx, NAN, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(dx, -0.02, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(rho, -1000.0, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(nu, NAN, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(cfl, -0.1, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(n_layers, -1, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(ppe_max_iterations, 0, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(time_stepping, 2, MDBC_STATUS_INVALID_ARGUMENT);
    BAD_PARAM(time_stepping, -1, MDBC_STATUS_INVALID_ARGUMENT);
    BAD_PARAM(ppe_preconditioner, 42, MDBC_STATUS_INVALID_ARGUMENT);
    BAD_PARAM(c_cut, 2, MDBC_STATUS_INVALID_ARGUMENT);
    BAD_PARAM(c_van, -1, MDBC_STATUS_INVALID_ARGUMENT);
    BAD_PARAM(first_order_mirror, 3, MDBC_STATUS_INVALID_ARGUMENT);
    BAD_PARAM(wall_guard, 2, MDBC_STATUS_INVALID_ARGUMENT);
    BAD_PARAM(shift_velocity_correction, 2, MDBC_STATUS_INVALID_ARGUMENT);
    BAD_PARAM(edge_velocity_fill, 1.5, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(edge_velocity_fill, NAN, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(log_law_wall_shear, 2, MDBC_STATUS_INVALID_ARGUMENT);
    BAD_PARAM(free_surface_connected, -1, MDBC_STATUS_INVALID_ARGUMENT);
    BAD_PARAM(free_surface_depth, -0.5, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(free_surface_depth, NAN, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(shift_pairing_coefficient, -0.2, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(shift_pairing_coefficient, INFINITY, MDBC_STATUS_INVALID_PARAMETER);
    BAD_PARAM(pressure_gradient, 2, MDBC_STATUS_INVALID_ARGUMENT);
#undef BAD_PARAM

    /* Fluid outside the walls: a geometry error. */
    EXPECT(mdbc_geometry_new(&outside), MDBC_STATUS_OK);
    EXPECT(mdbc_geometry_add_wall(outside, tank, 3, 0, 0, 0, 0, TANK_ID), MDBC_STATUS_OK);
    EXPECT(mdbc_geometry_add_fluid_rectangle(outside, 2.0, 2.0, 3.0, 3.0), MDBC_STATUS_OK);
    EXPECT(mdbc_solver_new(good, outside, &s), MDBC_STATUS_GEOMETRY_ERROR);
    CHECK(s == NULL);
    mdbc_geometry_free(outside);

    /* The good one. */
    EXPECT(mdbc_solver_new(good, g, &s), MDBC_STATUS_OK);
    CHECK(s != NULL);
    return s;
}

/* A step succeeds and moves the time on. */
static void check_steps(MdbcSolver *s) {
    MdbcStepReport r;
    double before = -1.0, after = -1.0;
    memset(&r, 0, sizeof r);
    EXPECT(mdbc_solver_time(s, &before), MDBC_STATUS_OK);
    EXPECT(mdbc_solver_step(s, &r), MDBC_STATUS_OK);
    EXPECT(mdbc_solver_time(s, &after), MDBC_STATUS_OK);
    CHECK(after > before && r.time == after && r.dt > 0.0 && r.n_fluid > 0);
    CHECK(isfinite(r.ppe_residual) && isfinite(r.max_speed));
}

/*
 * The two-call construction: mdbc_solver_create, then mdbc_solver_set_geometry. Bad input for
 * both, every solver function before the geometry, a rejected geometry then a good one, a
 * geometry set twice. `g` is the good tank geometry, with fluid.
 */
static void test_create_then_set_geometry(const MdbcParams *good, const MdbcGeometry *g) {
    MdbcSolver *s = NULL;
    MdbcParams p;
    MdbcGeometry *dry = NULL, *outside = NULL;
    MdbcStepReport r;
    const double tank[] = {0.0, 0.0, 0.4, 0.0, 0.4, 0.3};
    double pos[2], vel[2], prs[1], value = 0.0, fx = 0.0, fy = 0.0;
    int32_t kind[1], fs[1];
    int64_t steps = -1;
    size_t n_fluid = 0, n_dummy = 0, n = 0;
    double t_before = -1.0, t_after = -1.0;

    /* create: NULL arguments and bad parameters; the output is NULL after a failure. */
    EXPECT(mdbc_solver_create(NULL, &s), MDBC_STATUS_NULL_POINTER);
    CHECK(s == NULL);
    EXPECT(mdbc_solver_create(good, NULL), MDBC_STATUS_NULL_POINTER);
    p = *good;
    p.dx = NAN;
    s = (MdbcSolver *)&p; /* a stale value the failed call must overwrite with NULL */
    EXPECT(mdbc_solver_create(&p, &s), MDBC_STATUS_INVALID_PARAMETER);
    CHECK(s == NULL);
    CHECK(thread_message_contains("dx"));
    p = *good;
    p.time_stepping = 7;
    EXPECT(mdbc_solver_create(&p, &s), MDBC_STATUS_INVALID_ARGUMENT);
    CHECK(s == NULL);
    EXPECT(mdbc_solver_create(good, &s), MDBC_STATUS_OK);
    CHECK(s != NULL);

    /* Every solver function before the geometry. */
    memset(&r, 0, sizeof r);
    EXPECT_S(s, mdbc_solver_step(s, &r), MDBC_STATUS_NO_GEOMETRY);
    CHECK(thread_message_contains("geometry"));
    EXPECT_S(s, mdbc_solver_step_with(s, 1e-3, &r), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_advance_to(s, 0.01, &r, &steps), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_time(s, &value), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_steps(s, &steps), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_particle_counts(s, &n_fluid, &n_dummy), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_get_fields(s, pos, vel, prs, kind, fs, 1, &n),
             MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_pressure_at(s, 0.1, 0.01, &value), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_surface_elevation(s, 0.2, &value), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_set_wall_velocity(s, PADDLE_ID, 0.1, 0.0), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_wall_force(s, TANK_ID, &fx, &fy), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_write_vtk(s, "api_test_unset.vtp"), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_write_checkpoint(s, "api_test_unset.ckpt"), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_read_checkpoint(s, "api_test_unset.ckpt"), MDBC_STATUS_NO_GEOMETRY);
    EXPECT_S(s, mdbc_solver_set_linear_solver(s, "native", NULL), MDBC_STATUS_NO_GEOMETRY);

    /* set_geometry: NULL handle, NULL geometry. */
    EXPECT(mdbc_solver_set_geometry(NULL, g), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_set_geometry(s, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_step(s, &r), MDBC_STATUS_NO_GEOMETRY);

    /* Rejected geometries leave the handle without one, ready for another try. */
    EXPECT(mdbc_geometry_new(&dry), MDBC_STATUS_OK);
    EXPECT(mdbc_geometry_add_wall(dry, tank, 3, 0, 0, 0, 0, TANK_ID), MDBC_STATUS_OK);
    EXPECT_S(s, mdbc_solver_set_geometry(s, dry), MDBC_STATUS_NO_FLUID);
    EXPECT_S(s, mdbc_solver_time(s, &value), MDBC_STATUS_NO_GEOMETRY);
    EXPECT(mdbc_geometry_new(&outside), MDBC_STATUS_OK);
    EXPECT(mdbc_geometry_add_wall(outside, tank, 3, 0, 0, 0, 0, TANK_ID), MDBC_STATUS_OK);
    EXPECT(mdbc_geometry_add_fluid_rectangle(outside, 2.0, 2.0, 3.0, 3.0), MDBC_STATUS_OK);
    EXPECT_S(s, mdbc_solver_set_geometry(s, outside), MDBC_STATUS_GEOMETRY_ERROR);
    EXPECT_S(s, mdbc_solver_step(s, &r), MDBC_STATUS_NO_GEOMETRY);

    /* The good geometry, then steps. */
    EXPECT(mdbc_solver_set_geometry(s, g), MDBC_STATUS_OK);
    EXPECT(mdbc_solver_particle_counts(s, &n_fluid, &n_dummy), MDBC_STATUS_OK);
    CHECK(n_fluid > 0 && n_dummy > 0);
    check_steps(s);

    /* A second geometry is refused and the solver is untouched. */
    EXPECT(mdbc_solver_time(s, &t_before), MDBC_STATUS_OK);
    EXPECT_S(s, mdbc_solver_set_geometry(s, g), MDBC_STATUS_GEOMETRY_ALREADY_SET);
    CHECK(thread_message_contains("already"));
    EXPECT_S(s, mdbc_solver_set_geometry(s, outside), MDBC_STATUS_GEOMETRY_ALREADY_SET);
    EXPECT_S(s, mdbc_solver_set_geometry(s, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_solver_time(s, &t_after), MDBC_STATUS_OK);
    CHECK(t_after == t_before);
    EXPECT(mdbc_solver_steps(s, &steps), MDBC_STATUS_OK);
    CHECK(steps == 1);
    {
        size_t nf2 = 0, nd2 = 0;
        EXPECT(mdbc_solver_particle_counts(s, &nf2, &nd2), MDBC_STATUS_OK);
        CHECK(nf2 == n_fluid && nd2 == n_dummy);
    }
    check_steps(s);

    mdbc_geometry_free(dry);
    mdbc_geometry_free(outside);
    mdbc_solver_free(s);
}

static void test_solver(MdbcSolver *s) {
    MdbcStepReport r;
    size_t n_fluid = 0, n_dummy = 0, n = 0, got = 0;
    int64_t steps = -1;
    double t = -1.0, value = 0.0, fx = 0.0, fy = 0.0;
    double *pos, *vel, *pressure;
    int32_t *kind, *surface;
    char small[4];
    size_t len = 99;

    /* A fresh solver has an empty message. */
    CHECK(mdbc_solver_last_error(s, NULL, 0, &len) == MDBC_STATUS_BUFFER_TOO_SMALL);
    CHECK(len == 0);

    /* Counts, time and steps. */
    EXPECT(mdbc_solver_particle_counts(NULL, &n_fluid, &n_dummy), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_particle_counts(s, NULL, &n_dummy), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_particle_counts(s, &n_fluid, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_solver_particle_counts(s, &n_fluid, &n_dummy), MDBC_STATUS_OK);
    CHECK(n_fluid > 0 && n_dummy > 0);
    n = n_fluid + n_dummy;
    EXPECT(mdbc_solver_time(NULL, &t), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_time(s, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_solver_time(s, &t), MDBC_STATUS_OK);
    CHECK(t == 0.0);
    EXPECT(mdbc_solver_steps(NULL, &steps), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_steps(s, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_solver_steps(s, &steps), MDBC_STATUS_OK);
    CHECK(steps == 0);

    /* Steps: NULL handle or report, NaN, negative, zero and infinite dt. */
    EXPECT(mdbc_solver_step(NULL, &r), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_step(s, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_solver_step_with(NULL, 1e-4, &r), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_step_with(s, 1e-4, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_step_with(s, NAN, &r), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_step_with(s, -1e-4, &r), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_step_with(s, 0.0, &r), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_step_with(s, INFINITY, &r), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_solver_steps(s, &steps), MDBC_STATUS_OK);
    CHECK(steps == 0);
    check_steps(s);
    EXPECT(mdbc_solver_step_with(s, 5e-4, &r), MDBC_STATUS_OK);
    CHECK(r.dt == 5e-4);

    /* Advancing: NULL outputs, NaN, infinite and past end times, then a real advance. */
    EXPECT(mdbc_solver_time(s, &t), MDBC_STATUS_OK);
    EXPECT(mdbc_solver_advance_to(NULL, t + 1e-3, &r, &steps), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_advance_to(s, t + 1e-3, NULL, &steps), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_advance_to(s, t + 1e-3, &r, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_advance_to(s, NAN, &r, &steps), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_advance_to(s, INFINITY, &r, &steps), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_advance_to(s, -1.0, &r, &steps), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_solver_advance_to(s, t + 2e-3, &r, &steps), MDBC_STATUS_OK);
    CHECK(steps >= 1 && fabs(r.time - (t + 2e-3)) < 1e-12);

    /* Fields: NULL handle, each NULL buffer, NULL count, a buffer one too short. */
    pos = malloc(2 * n * sizeof *pos);
    vel = malloc(2 * n * sizeof *vel);
    pressure = malloc(n * sizeof *pressure);
    kind = malloc(n * sizeof *kind);
    surface = malloc(n * sizeof *surface);
    CHECK(pos != NULL && vel != NULL && pressure != NULL && kind != NULL && surface != NULL);
    EXPECT(mdbc_solver_get_fields(NULL, pos, vel, pressure, kind, surface, n, &got),
           MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_get_fields(s, NULL, vel, pressure, kind, surface, n, &got),
             MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_get_fields(s, pos, NULL, pressure, kind, surface, n, &got),
             MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_get_fields(s, pos, vel, NULL, kind, surface, n, &got),
             MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_get_fields(s, pos, vel, pressure, NULL, surface, n, &got),
             MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_get_fields(s, pos, vel, pressure, kind, NULL, n, &got),
             MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_get_fields(s, pos, vel, pressure, kind, surface, n, NULL),
             MDBC_STATUS_NULL_POINTER);
    got = 0;
    pos[0] = -7.0;
    EXPECT_S(s, mdbc_solver_get_fields(s, pos, vel, pressure, kind, surface, n - 1, &got),
             MDBC_STATUS_BUFFER_TOO_SMALL);
    CHECK(got == n && pos[0] == -7.0);
    EXPECT_S(s, mdbc_solver_get_fields(s, pos, vel, pressure, kind, surface, 0, &got),
             MDBC_STATUS_BUFFER_TOO_SMALL);
    CHECK(got == n);
    EXPECT(mdbc_solver_get_fields(s, pos, vel, pressure, kind, surface, n, &got), MDBC_STATUS_OK);
    CHECK(got == n && kind[0] == 0 && kind[n - 1] == 1 && surface[n - 1] == 0);
    CHECK(isfinite(pos[0]) && isfinite(vel[0]) && isfinite(pressure[0]));
    free(pos);
    free(vel);
    free(pressure);
    free(kind);
    free(surface);

    /* Probes: NULL handle and output, NaN and infinite points, a dry point. */
    EXPECT(mdbc_solver_pressure_at(NULL, 0.2, 0.02, &value), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_pressure_at(s, 0.2, 0.02, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_pressure_at(s, NAN, 0.02, &value), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_pressure_at(s, 0.2, INFINITY, &value), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_pressure_at(s, 5.0, 5.0, &value), MDBC_STATUS_DRY);
    CHECK(isnan(value));
    EXPECT(mdbc_solver_pressure_at(s, 0.2, 0.02, &value), MDBC_STATUS_OK);
    CHECK(value > 0.0 && value < 2.0 * 1000.0 * 9.81 * 0.1);
    /* Many points at once: the single readings bit for bit, NaN where dry; bad input writes
       nothing. */
    {
        const double pts[6] = {0.2, 0.02, 5.0, 5.0, 0.1, 0.05};
        const double bad[4] = {0.2, 0.02, NAN, 0.02};
        double many[3] = {-1.0, -1.0, -1.0};
        double one = 0.0;
        EXPECT(mdbc_solver_pressures_at(NULL, pts, 3, many), MDBC_STATUS_NULL_POINTER);
        EXPECT_S(s, mdbc_solver_pressures_at(s, NULL, 3, many), MDBC_STATUS_NULL_POINTER);
        EXPECT_S(s, mdbc_solver_pressures_at(s, pts, 3, NULL), MDBC_STATUS_NULL_POINTER);
        EXPECT_S(s, mdbc_solver_pressures_at(s, bad, 2, many), MDBC_STATUS_INVALID_ARGUMENT);
        CHECK(many[0] == -1.0 && many[1] == -1.0 && many[2] == -1.0);
        EXPECT(mdbc_solver_pressures_at(s, NULL, 0, many), MDBC_STATUS_OK);
        EXPECT(mdbc_solver_pressures_at(s, pts, 3, many), MDBC_STATUS_OK);
        CHECK(many[0] == value && isnan(many[1]));
        EXPECT(mdbc_solver_pressure_at(s, 0.1, 0.05, &one), MDBC_STATUS_OK);
        CHECK(many[2] == one);
    }
    EXPECT(mdbc_solver_surface_elevation(NULL, 0.2, &value), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_surface_elevation(s, 0.2, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_surface_elevation(s, NAN, &value), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_surface_elevation(s, 7.0, &value), MDBC_STATUS_DRY);
    CHECK(isnan(value));
    EXPECT(mdbc_solver_surface_elevation(s, 0.2, &value), MDBC_STATUS_OK);
    CHECK(fabs(value - 0.1) < 0.02);

    /* Wall velocity: NULL handle, a missing and a negative id, a fixed wall, NaN components. */
    EXPECT(mdbc_solver_set_wall_velocity(NULL, PADDLE_ID, 0.01, 0.0), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_set_wall_velocity(s, MISSING_ID, 0.01, 0.0), MDBC_STATUS_UNKNOWN_WALL);
    EXPECT_S(s, mdbc_solver_set_wall_velocity(s, -1, 0.01, 0.0), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_set_wall_velocity(s, TANK_ID, 0.01, 0.0),
             MDBC_STATUS_WALL_NOT_MOVABLE);
    EXPECT_S(s, mdbc_solver_set_wall_velocity(s, PADDLE_ID, NAN, 0.0),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_set_wall_velocity(s, PADDLE_ID, 0.0, INFINITY),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_solver_set_wall_velocity(s, PADDLE_ID, 0.01, 0.0), MDBC_STATUS_OK);
    check_steps(s);
    EXPECT(mdbc_solver_set_wall_velocity(s, PADDLE_ID, 0.0, 0.0), MDBC_STATUS_OK);

    /* Wall force: NULL handle and outputs, a missing and a negative id. */
    EXPECT(mdbc_solver_wall_force(NULL, PADDLE_ID, &fx, &fy), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_wall_force(s, PADDLE_ID, NULL, &fy), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_wall_force(s, PADDLE_ID, &fx, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_wall_force(s, MISSING_ID, &fx, &fy), MDBC_STATUS_UNKNOWN_WALL);
    EXPECT_S(s, mdbc_solver_wall_force(s, -5, &fx, &fy), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_solver_wall_force(s, PADDLE_ID, &fx, &fy), MDBC_STATUS_OK);
    CHECK(isfinite(fx) && isfinite(fy) && fx < 0.0);
    EXPECT(mdbc_solver_wall_force(s, TANK_ID, &fx, &fy), MDBC_STATUS_OK);
    CHECK(isfinite(fx) && isfinite(fy) && fy < 0.0);

    /* VTK output: NULL handle and path, a path that is not UTF-8, a missing directory. */
    EXPECT(mdbc_solver_write_vtk(NULL, "api_test.vtp"), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_write_vtk(s, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_write_vtk(s, "api_test_\xff.vtp"), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_write_vtk(s, "no/such/dir/api_test.vtp"), MDBC_STATUS_IO_ERROR);
    EXPECT(mdbc_solver_write_vtk(s, "api_test.vtp"), MDBC_STATUS_OK);
    {
        FILE *f = fopen("api_test.vtp", "rb");
        CHECK(f != NULL);
        if (f != NULL) {
            CHECK(fgetc(f) != EOF);
            fclose(f);
        }
        CHECK(remove("api_test.vtp") == 0);
    }

    /* Checkpoints: NULL handle and path, a path that is not UTF-8, a missing directory and file,
     * a file that is not a checkpoint; then one written, a step taken, and the checkpoint read
     * back: the solver is at the checkpoint's time again. */
    {
        double t_written = -1.0, t_now = -1.0;
        FILE *f;
        EXPECT(mdbc_solver_write_checkpoint(NULL, "api_test.ckpt"), MDBC_STATUS_NULL_POINTER);
        EXPECT_S(s, mdbc_solver_write_checkpoint(s, NULL), MDBC_STATUS_NULL_POINTER);
        EXPECT_S(s, mdbc_solver_write_checkpoint(s, "api_test_\xff.ckpt"),
                 MDBC_STATUS_INVALID_ARGUMENT);
        EXPECT_S(s, mdbc_solver_write_checkpoint(s, "no/such/dir/api_test.ckpt"),
                 MDBC_STATUS_IO_ERROR);
        EXPECT(mdbc_solver_read_checkpoint(NULL, "api_test.ckpt"), MDBC_STATUS_NULL_POINTER);
        EXPECT_S(s, mdbc_solver_read_checkpoint(s, NULL), MDBC_STATUS_NULL_POINTER);
        EXPECT_S(s, mdbc_solver_read_checkpoint(s, "no/such/dir/api_test.ckpt"),
                 MDBC_STATUS_IO_ERROR);
        f = fopen("api_test_bad.ckpt", "wb");
        CHECK(f != NULL);
        if (f != NULL) {
            fputs("not a checkpoint", f);
            fclose(f);
        }
        EXPECT_S(s, mdbc_solver_read_checkpoint(s, "api_test_bad.ckpt"),
                 MDBC_STATUS_BAD_CHECKPOINT);
        CHECK(remove("api_test_bad.ckpt") == 0);
        EXPECT(mdbc_solver_time(s, &t_written), MDBC_STATUS_OK);
        EXPECT(mdbc_solver_write_checkpoint(s, "api_test.ckpt"), MDBC_STATUS_OK);
        check_steps(s);
        EXPECT(mdbc_solver_time(s, &t_now), MDBC_STATUS_OK);
        CHECK(t_now > t_written);
        EXPECT(mdbc_solver_read_checkpoint(s, "api_test.ckpt"), MDBC_STATUS_OK);
        EXPECT(mdbc_solver_time(s, &t_now), MDBC_STATUS_OK);
        CHECK(t_now == t_written);
        CHECK(remove("api_test.ckpt") == 0);
    }

    /* The solver's message: NULL handle, NULL length, short buffer. */
    CHECK(mdbc_solver_last_error(NULL, small, sizeof small, &len) == MDBC_STATUS_NULL_POINTER);
    CHECK(mdbc_solver_last_error(s, small, sizeof small, NULL) == MDBC_STATUS_NULL_POINTER);
    CHECK(mdbc_solver_last_error(s, NULL, 4, &len) == MDBC_STATUS_NULL_POINTER);
    CHECK(mdbc_solver_last_error(s, small, sizeof small, &len) == MDBC_STATUS_BUFFER_TOO_SMALL);
    CHECK(len > sizeof small && strlen(small) == sizeof small - 1);

    /* After every bad call the solver still steps. */
    check_steps(s);
}

/*
 * The PPE solver by name: bad arguments, "native" with and without an (empty) options string,
 * and "petsc": with bad options, then good ones, in a library built with the `petsc` feature;
 * NOT_BUILT otherwise. Each accepted choice takes a step; the solver ends on "native".
 */
static void test_linear_solver(MdbcSolver *s) {
    MdbcStatus st;
    EXPECT(mdbc_solver_set_linear_solver(NULL, "native", NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_set_linear_solver(s, NULL, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_set_linear_solver(s, "nonsense", NULL), MDBC_STATUS_INVALID_ARGUMENT);
    CHECK(thread_message_contains("nonsense"));
    EXPECT_S(s, mdbc_solver_set_linear_solver(s, "\xff", NULL), MDBC_STATUS_INVALID_ARGUMENT);
    CHECK(thread_message_contains("UTF-8"));
    EXPECT_S(s, mdbc_solver_set_linear_solver(s, "native", "-ksp_type gmres"),
             MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT_S(s, mdbc_solver_set_linear_solver(s, "petsc", "\xff"), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_solver_set_linear_solver(s, "native", NULL), MDBC_STATUS_OK);
    check_steps(s);
    EXPECT(mdbc_solver_set_linear_solver(s, "native", ""), MDBC_STATUS_OK);
    check_steps(s);
    st = mdbc_solver_set_linear_solver(s, "petsc", NULL);
    if (st == MDBC_STATUS_NOT_BUILT) {
        CHECK(thread_message_contains("--features petsc"));
        CHECK(solver_message_set(s));
    } else {
        CHECK(st == MDBC_STATUS_OK);
        check_steps(s);
        EXPECT_S(s, mdbc_solver_set_linear_solver(s, "petsc", "-pc_type nonsense"),
                 MDBC_STATUS_INVALID_ARGUMENT);
        CHECK(thread_message_contains("nonsense"));
        EXPECT(mdbc_solver_set_linear_solver(s, "petsc", "-ksp_type gmres -pc_type jacobi"),
               MDBC_STATUS_OK);
        check_steps(s);
    }
    EXPECT(mdbc_solver_set_linear_solver(s, "native", NULL), MDBC_STATUS_OK);
    check_steps(s);
}

/*
 * Threads: NULL arguments, a count above the limit; a pool of two threads of the handle's own,
 * read back, a step on it, and back to the shared pool.
 */
static void test_threads(MdbcSolver *s) {
    size_t n = 0, shared = 0;
    EXPECT(mdbc_solver_set_threads(NULL, 2), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_solver_threads(NULL, &n), MDBC_STATUS_NULL_POINTER);
    EXPECT_S(s, mdbc_solver_threads(s, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_solver_threads(s, &shared), MDBC_STATUS_OK);
    CHECK(shared >= 1);
    EXPECT_S(s, mdbc_solver_set_threads(s, 100000), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_solver_set_threads(s, 2), MDBC_STATUS_OK);
    EXPECT(mdbc_solver_threads(s, &n), MDBC_STATUS_OK);
    CHECK(n == 2);
    check_steps(s);
    EXPECT(mdbc_solver_set_threads(s, 0), MDBC_STATUS_OK);
    EXPECT(mdbc_solver_threads(s, &n), MDBC_STATUS_OK);
    CHECK(n == shared);
}

/*
 * HDF5 output: NULL arguments and a rejected probe name; in a library built with the `hdf5`
 * feature a file with two probes, a frame and a row, a row of the wrong length, and the close;
 * NOT_BUILT otherwise. The solver ends as it was.
 */
static void test_hdf5(MdbcSolver *s) {
    const char *names[2] = {"p_floor", "eta_mid"};
    const char *bad[1] = {"t"};
    double row[2] = {1.0, 0.1};
    MdbcHdf5 *h5 = (MdbcHdf5 *)&checks; /* must come back NULL on error */
    MdbcStatus st;
    EXPECT(mdbc_hdf5_create(NULL, "api_test.h5", names, 2, &h5), MDBC_STATUS_NULL_POINTER);
    CHECK(h5 == NULL);
    EXPECT(mdbc_hdf5_create(s, "api_test.h5", names, 2, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_hdf5_create(s, NULL, names, 2, &h5), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_hdf5_write_frame(NULL, s), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_hdf5_append_probes(NULL, 0.0, row, 2), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_hdf5_close(NULL), MDBC_STATUS_OK);
    st = mdbc_hdf5_create(s, "api_test.h5", names, 2, &h5);
    if (st == MDBC_STATUS_NOT_BUILT) {
        CHECK(h5 == NULL);
        CHECK(thread_message_contains("--features hdf5"));
        return;
    }
    CHECK(st == MDBC_STATUS_OK && h5 != NULL);
    EXPECT(mdbc_hdf5_write_frame(h5, s), MDBC_STATUS_OK);
    EXPECT(mdbc_hdf5_append_probes(h5, 0.5, row, 2), MDBC_STATUS_OK);
    EXPECT(mdbc_hdf5_append_probes(h5, 0.5, row, 1), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_hdf5_append_probes(h5, NAN, row, 2), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_hdf5_write_frame(h5, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_hdf5_close(h5), MDBC_STATUS_OK);
    CHECK(remove("api_test.h5") == 0);
    printf("api_test: HDF5 file written and closed\n");
    h5 = (MdbcHdf5 *)&checks;
    EXPECT(mdbc_hdf5_create(s, "api_test_bad.h5", bad, 1, &h5), MDBC_STATUS_INVALID_ARGUMENT);
    CHECK(h5 == NULL);
    check_steps(s);
}

/*
 * The piston wave maker: the d = 0.266 m breakwater's waves (H = 0.1 m, T = 1.3 s). By hand
 * (tests/waves.rs): stroke S = 0.11369 m, Madsen's A2 = 2.1600e-3 m. At t = 4 T, after the
 * 2.6 s ramp, cos(omega t) = 1 and sin(2 omega t) = 0: the displacement is 0 and the velocity
 * -2 omega A2 = -0.020880 m/s with the second order, 0 without.
 */
static void test_piston(MdbcSolver *s) {
    MdbcPiston linear, second, bad;
    double x = 1.0, v = 1.0;
    EXPECT(mdbc_piston_init(0.1, 1.3, 0.266, 2.6, 1, 9.81, &linear), MDBC_STATUS_OK);
    EXPECT(mdbc_piston_init(0.1, 1.3, 0.266, 2.6, 2, 9.81, &second), MDBC_STATUS_OK);
    CHECK(fabs(linear.stroke - 0.11369) < 5e-5 && linear.second_order == 0.0);
    CHECK(second.stroke == linear.stroke && fabs(second.second_order / 2.16e-3 - 1.0) < 2e-4);
    CHECK(fabs(second.omega - 2.0 * 3.14159265358979 / 1.3) < 1e-9);
    EXPECT(mdbc_piston_motion(&linear, 0.0, &x, &v), MDBC_STATUS_OK);
    CHECK(x == 0.0 && v == 0.0);
    EXPECT(mdbc_piston_motion(&linear, 5.2, &x, &v), MDBC_STATUS_OK);
    CHECK(fabs(x) < 1e-12 && fabs(v) < 1e-12);
    EXPECT(mdbc_piston_motion(&second, 5.2, &x, &v), MDBC_STATUS_OK);
    CHECK(fabs(x) < 1e-12 && fabs(v + 0.020880) < 1e-5);
    /* Bad input: the output is left as it was. */
    bad = linear;
    EXPECT(mdbc_piston_init(0.1, 1.3, 0.266, 2.6, 1, 9.81, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_piston_init(NAN, 1.3, 0.266, 2.6, 1, 9.81, &bad), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_piston_init(0.1, -1.3, 0.266, 2.6, 1, 9.81, &bad), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_piston_init(0.1, 1.3, 0.266, -1.0, 1, 9.81, &bad), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_piston_init(0.1, 1.3, 0.266, 2.6, 3, 9.81, &bad), MDBC_STATUS_INVALID_ARGUMENT);
    EXPECT(mdbc_piston_init(0.1, 1.3, 0.266, 2.6, 1, 0.0, &bad), MDBC_STATUS_INVALID_ARGUMENT);
    /* H L^2 / d^3 = 0.1 x 6.396^2 / 0.125 = 32.7 > 8 pi^2 / 3 for T = 3 s at d = 0.5 m. */
    EXPECT(mdbc_piston_init(0.1, 3.0, 0.5, 2.6, 2, 9.81, &bad), MDBC_STATUS_INVALID_ARGUMENT);
    CHECK(thread_message_contains("8 pi^2 / 3"));
    CHECK(memcmp(&bad, &linear, sizeof bad) == 0);
    EXPECT(mdbc_piston_motion(NULL, 1.0, &x, &v), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_piston_motion(&linear, 1.0, NULL, &v), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_piston_motion(&linear, 1.0, &x, NULL), MDBC_STATUS_NULL_POINTER);
    EXPECT(mdbc_piston_motion(&linear, NAN, &x, &v), MDBC_STATUS_INVALID_ARGUMENT);
    bad.stroke = -1.0;
    EXPECT(mdbc_piston_motion(&bad, 1.0, &x, &v), MDBC_STATUS_INVALID_ARGUMENT);
    bad = linear;
    bad.second_order = INFINITY;
    EXPECT(mdbc_piston_motion(&bad, 1.0, &x, &v), MDBC_STATUS_INVALID_ARGUMENT);
    /* The paddle takes the velocity, and is stopped again. */
    EXPECT(mdbc_piston_motion(&second, 1.0, &x, &v), MDBC_STATUS_OK);
    EXPECT(mdbc_solver_set_wall_velocity(s, PADDLE_ID, v, 0.0), MDBC_STATUS_OK);
    EXPECT(mdbc_solver_set_wall_velocity(s, PADDLE_ID, 0.0, 0.0), MDBC_STATUS_OK);
}

int main(void) {
    MdbcParams params;
    MdbcGeometry *g;
    MdbcSolver *s, *twin = NULL;

    test_version_and_sizes();
    test_status_names();
    test_last_error_message();
    test_params(&params);
    g = test_geometry();
    s = test_constructor(&params, g);
    /* The geometry was copied: a second solver from the same geometry, freed straight away. */
    EXPECT(mdbc_solver_new(&params, g, &twin), MDBC_STATUS_OK);
    mdbc_solver_free(twin);
    test_create_then_set_geometry(&params, g);
    mdbc_geometry_free(g);
    test_solver(s);
    test_linear_solver(s);
    test_hdf5(s);
    test_threads(s);
    test_piston(s);
    mdbc_solver_free(s);
    mdbc_solver_free(NULL);
    printf("api_test: %d checks passed\n", checks);
    return 0;
}
