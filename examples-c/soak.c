/*
 * Handle churn and a long run through the C interface of mdbc_isph, for memory checkers
 * (Valgrind, AddressSanitizer/LeakSanitizer) and for the resident-set size.
 *
 *   soak [HANDLES [STEPS]] [--no-rss]
 *
 * 1. HANDLES times (default 10000): parameters, a geometry (a 0.2 m x 0.1 m tank, water 0.05 m
 *    deep at dx = 0.025 m: 8 fluid particles), a solver, one step, the fields copied out, and
 *    both handles freed. The resident-set size (Linux /proc/self/statm) is read after a tenth of
 *    the handles and again at the end; it must not grow by more than 1 MiB over the other nine
 *    tenths (a leak of even 100 bytes per handle would show as 0.9 MB at 10^4 handles).
 *    --no-rss skips this check (sanitisers keep freed memory in quarantine).
 * 2. One solver for STEPS steps (default 1000) of a still tank at dx = 0.02 m (a 0.4 m x 0.2 m
 *    tank, water 0.1 m deep: 100 fluid particles), every status checked, the fields read every
 *    100 steps: every value finite, the fastest particle below 1 % of sqrt(g H) (water at rest).
 *
 * Prints one line per part and "soak: checks passed"; exits non-zero on any error status or
 * failed check.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mdbc_isph.h"

static int fail(const char *what, MdbcStatus status) {
    char message[1024];
    size_t len = 0;
    mdbc_last_error_message(message, sizeof message, &len);
    fprintf(stderr, "soak: %s failed: %s: %s\n", what, mdbc_status_name(status), message);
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

/* Resident-set size in bytes, or -1 where /proc/self/statm cannot be read. */
static long resident_bytes(void) {
    long pages_total = 0, pages_resident = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (f == NULL) {
        return -1;
    }
    if (fscanf(f, "%ld %ld", &pages_total, &pages_resident) != 2) {
        pages_resident = -1;
    }
    fclose(f);
    return pages_resident < 0 ? -1 : pages_resident * 4096L;
}

/* A solver for a `width` x `height` open tank with water `depth` deep at spacing `dx`. */
static int make_solver(double width, double height, double depth, double dx,
                       MdbcSolver **solver_out) {
    int rc = 0;
    MdbcParams params;
    MdbcGeometry *geometry = NULL;
    const double tank[] = {0.0, height, 0.0, 0.0, width, 0.0, width, height};
    CHECK(mdbc_params_init(&params));
    params.dx = dx;
    CHECK(mdbc_geometry_new(&geometry));
    CHECK(mdbc_geometry_add_wall(geometry, tank, 4, 0, MDBC_FLUID_SIDE_LEFT,
                                 MDBC_WALL_CONDITION_NO_SLIP, MDBC_WALL_MOTION_FIXED, 1));
    CHECK(mdbc_geometry_add_fluid_rectangle(geometry, 0.0, 0.0, width, depth));
    CHECK(mdbc_solver_new(&params, geometry, solver_out));
done:
    mdbc_geometry_free(geometry);
    return rc;
}

/* Copies the fields out; returns the largest speed, or -1 when a value is not finite. */
static double max_speed(MdbcSolver *solver, int *rc) {
    size_t n_fluid = 0, n_dummy = 0, n = 0, i;
    double *pos = NULL, *vel = NULL, *p = NULL, vmax = 0.0;
    int32_t *kind = NULL, *fs = NULL;
    MdbcStatus s = mdbc_solver_particle_counts(solver, &n_fluid, &n_dummy);
    if (s != MDBC_STATUS_OK) {
        *rc = fail("mdbc_solver_particle_counts", s);
        return -1.0;
    }
    n = n_fluid + n_dummy;
    pos = malloc(2 * n * sizeof *pos);
    vel = malloc(2 * n * sizeof *vel);
    p = malloc(n * sizeof *p);
    kind = malloc(n * sizeof *kind);
    fs = malloc(n * sizeof *fs);
    if (pos == NULL || vel == NULL || p == NULL || kind == NULL || fs == NULL) {
        fprintf(stderr, "soak: out of memory\n");
        *rc = 1;
        vmax = -1.0;
        goto done;
    }
    s = mdbc_solver_get_fields(solver, pos, vel, p, kind, fs, n, &n);
    if (s != MDBC_STATUS_OK) {
        *rc = fail("mdbc_solver_get_fields", s);
        vmax = -1.0;
        goto done;
    }
    for (i = 0; i < n; ++i) {
        double v = hypot(vel[2 * i], vel[2 * i + 1]);
        if (!isfinite(pos[2 * i]) || !isfinite(pos[2 * i + 1]) || !isfinite(v) ||
            !isfinite(p[i])) {
            fprintf(stderr, "soak: particle %zu has a value that is not finite\n", i);
            *rc = 1;
            vmax = -1.0;
            goto done;
        }
        if (kind[i] == 0 && v > vmax) {
            vmax = v;
        }
    }
done:
    free(pos);
    free(vel);
    free(p);
    free(kind);
    free(fs);
    return vmax;
}

int main(int argc, char **argv) {
    int rc = 0, check_rss = 1, positional = 0, k;
    long handles = 10000, steps = 1000, h, rss_early = -1, rss_late = -1;
    MdbcSolver *solver = NULL;
    MdbcStepReport report;
    double vmax_seen = 0.0;
    const double depth = 0.1, limit = 0.01 * sqrt(9.81 * depth);

    for (k = 1; k < argc; ++k) {
        if (strcmp(argv[k], "--no-rss") == 0) {
            check_rss = 0;
        } else if (positional == 0) {
            handles = atol(argv[k]);
            positional = 1;
        } else {
            steps = atol(argv[k]);
        }
    }
    if (handles < 10 || steps < 1) {
        fprintf(stderr, "usage: soak [HANDLES >= 10 [STEPS >= 1]] [--no-rss]\n");
        return 2;
    }

    for (h = 0; h < handles; ++h) {
        double v;
        if (make_solver(0.2, 0.1, 0.05, 0.025, &solver) != 0) {
            rc = 1;
            goto done;
        }
        CHECK(mdbc_solver_step(solver, &report));
        v = max_speed(solver, &rc);
        if (v < 0.0) {
            goto done;
        }
        mdbc_solver_free(solver);
        solver = NULL;
        if (h + 1 == handles / 10) {
            rss_early = resident_bytes();
        }
    }
    rss_late = resident_bytes();
    printf("handles: %ld created, stepped and freed; resident set %.2f MiB after %ld, %.2f MiB "
           "after %ld\n",
           handles, rss_early / 1048576.0, handles / 10, rss_late / 1048576.0, handles);
    if (check_rss && rss_early > 0 && rss_late - rss_early > 1048576L) {
        fprintf(stderr, "soak: the resident set grew by %ld bytes over %ld handles\n",
                rss_late - rss_early, handles - handles / 10);
        rc = 1;
        goto done;
    }

    if (make_solver(0.4, 0.2, depth, 0.02, &solver) != 0) {
        rc = 1;
        goto done;
    }
    for (h = 1; h <= steps; ++h) {
        CHECK(mdbc_solver_step(solver, &report));
        if (h % 100 == 0 || h == steps) {
            double v = max_speed(solver, &rc);
            if (v < 0.0) {
                goto done;
            }
            if (v > vmax_seen) {
                vmax_seen = v;
            }
        }
    }
    printf("run: %ld steps to t = %.4f s, fastest particle %.3e m/s (limit %.3e)\n", steps,
           report.time, vmax_seen, limit);
    if (!(vmax_seen < limit)) {
        fprintf(stderr, "soak: the still water moved at %g m/s\n", vmax_seen);
        rc = 1;
        goto done;
    }
    printf("soak: checks passed\n");

done:
    mdbc_solver_free(solver);
    return rc;
}
