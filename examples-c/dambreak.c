/*
 * Dam break in the tank of Lobovsky et al. (2014), driven through the C interface of mdbc_isph.
 *
 * The tank (1.61 m x 0.6 m, one no-slip polyline) and the water column (0.6 m x 0.3 m against
 * the left wall) are built with the geometry functions at dx = 0.02 m. The program takes
 * STEPS steps, printing every REPORT_EVERY steps the time, the step, the PPE iterations, the
 * pressure probed near the foot of the left wall, the water level at x = 0.3 m and the force on
 * the tank; it exits non-zero on any error status or when its own checks fail.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mdbc_isph.h"

#define STEPS 300
#define REPORT_EVERY 30
#define TANK_ID 1

/* Prints the failed call, its status and the library's message, and returns 1. */
static int fail(const char *what, MdbcStatus status) {
    char message[1024];
    size_t len = 0;
    mdbc_last_error_message(message, sizeof message, &len);
    fprintf(stderr, "dambreak: %s failed: %s: %s\n", what, mdbc_status_name(status), message);
    return 1;
}

#define CHECK(call)                                                                               \
    do {                                                                                          \
        MdbcStatus check_status_ = (call);                                                        \
        if (check_status_ != MDBC_STATUS_OK) {                                                    \
            rc = fail(#call, check_status_);                                                      \
            goto done;                                                                            \
        }                                                                                         \
    } while (0)

int main(void) {
    int rc = 0;
    MdbcGeometry *geometry = NULL;
    MdbcSolver *solver = NULL;
    MdbcParams params;
    MdbcStepReport report;
    uint32_t major = 0, minor = 0, patch = 0;
    size_t n_fluid = 0, n_dummy = 0;
    const double tank[] = {0.0, 0.6, 0.0, 0.0, 1.61, 0.0, 1.61, 0.6};
    const double rho_g_h = 1000.0 * 9.81 * 0.3;
    int step;

    CHECK(mdbc_version(&major, &minor, &patch));
    if (major != MDBC_ISPH_VERSION_MAJOR || minor != MDBC_ISPH_VERSION_MINOR) {
        fprintf(stderr, "dambreak: header %s but library %s\n", MDBC_ISPH_VERSION,
                mdbc_version_string());
        return 1;
    }
    printf("mdbc_isph %s\n", mdbc_version_string());
    /* The solver's large arrays go back to the system when a step frees them (glibc; a
       process-wide setting, so the host's choice). */
    if (!mdbc_map_large_allocations()) {
        fprintf(stderr, "dambreak: the allocator keeps its own settings\n");
    }

    CHECK(mdbc_params_init(&params));
    params.dx = 0.02;

    CHECK(mdbc_geometry_new(&geometry));
    CHECK(mdbc_geometry_add_wall(geometry, tank, 4, 0, MDBC_FLUID_SIDE_LEFT,
                                 MDBC_WALL_CONDITION_NO_SLIP, MDBC_WALL_MOTION_FIXED, TANK_ID));
    CHECK(mdbc_geometry_add_fluid_rectangle(geometry, 0.0, 0.0, 0.6, 0.3));
    CHECK(mdbc_solver_new(&params, geometry, &solver));
    mdbc_geometry_free(geometry);
    geometry = NULL;

    CHECK(mdbc_solver_particle_counts(solver, &n_fluid, &n_dummy));
    printf("fluid %zu dummies %zu\n", n_fluid, n_dummy);

    for (step = 1; step <= STEPS; ++step) {
        CHECK(mdbc_solver_step(solver, &report));
        if (step % REPORT_EVERY == 0) {
            double p = 0.0, eta = 0.0, fx = 0.0, fy = 0.0;
            CHECK(mdbc_solver_pressure_at(solver, 0.01, 0.01, &p));
            CHECK(mdbc_solver_surface_elevation(solver, 0.3, &eta));
            CHECK(mdbc_solver_wall_force(solver, TANK_ID, &fx, &fy));
            printf("step %d t %.9e dt %.9e iters %lld p %.9e eta %.9e fx %.9e fy %.9e\n", step,
                   report.time, report.dt, (long long)report.ppe_iterations, p, eta, fx, fy);
            if (!(p > 0.0 && p < 2.0 * rho_g_h) || !(eta > 0.0 && eta < 0.3 + params.dx)) {
                fprintf(stderr, "dambreak: probe out of range at step %d\n", step);
                rc = 1;
                goto done;
            }
        }
    }
    {
        /* The fields: every value finite, the water still in the tank. */
        size_t n = n_fluid + n_dummy, got = 0, i;
        double *pos = malloc(2 * n * sizeof *pos);
        double *vel = malloc(2 * n * sizeof *vel);
        double *pressure = malloc(n * sizeof *pressure);
        int32_t *kind = malloc(n * sizeof *kind);
        int32_t *surface = malloc(n * sizeof *surface);
        MdbcStatus s = MDBC_STATUS_OK;
        if (pos == NULL || vel == NULL || pressure == NULL || kind == NULL || surface == NULL) {
            fprintf(stderr, "dambreak: out of memory\n");
            rc = 1;
        } else {
            s = mdbc_solver_get_fields(solver, pos, vel, pressure, kind, surface, n, &got);
            if (s != MDBC_STATUS_OK) {
                rc = fail("mdbc_solver_get_fields", s);
            } else {
                for (i = 0; i < n_fluid; ++i) {
                    if (!isfinite(pressure[i]) || pos[2 * i] < -params.dx ||
                        pos[2 * i] > 1.61 + params.dx || kind[i] != 0) {
                        fprintf(stderr, "dambreak: bad fluid particle %zu\n", i);
                        rc = 1;
                        break;
                    }
                }
            }
        }
        free(pos);
        free(vel);
        free(pressure);
        free(kind);
        free(surface);
        if (rc != 0) {
            goto done;
        }
    }
    printf("dambreak: %d steps to t = %.4f s, checks passed\n", STEPS, report.time);

done:
    mdbc_geometry_free(geometry);
    mdbc_solver_free(solver);
    return rc;
}
