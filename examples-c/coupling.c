/*
 * A host coupling loop driven through the C interface of mdbc_isph: a piston paddle pushing the
 * water of a small tank.
 *
 * The tank is a fixed no-slip polyline (id 1): the floor from (0, 0) to (0.8, 0) and the right
 * wall up to (0.8, 0.4). The paddle is a separate wall with prescribed motion (id 2) from
 * (0, 0.4) down to (0, 0); its lower end meets the floor's first point, so the two walls form one
 * corner. The water fills 0.8 m x 0.2 m at dx = 0.02 m.
 *
 * Each step the host prescribes the paddle velocity v(t) = A w cos(w t) (a stroke of amplitude A),
 * takes one step and reads back the force of the water on the paddle, as a coupled body would.
 * The program prints t, the paddle velocity and the force every REPORT_EVERY steps, and exits
 * non-zero on any error status or when its own checks fail:
 *   - every force is finite;
 *   - at the start, the horizontal force is the hydrostatic thrust -rho g d^2 / 2 per metre
 *     within 15 %;
 *   - over the run, the mean horizontal force opposes the paddle's push (is negative) and stays
 *     within 25 % of the hydrostatic thrust;
 *   - the paddle's dynamic force (the force less the thrust) resists its acceleration on average:
 *     the mean of (fx - fx0) * a is negative, a the paddle's acceleration.
 */
#include <math.h>
#include <stdio.h>

#include "mdbc_isph.h"

#define STEPS 400
#define REPORT_EVERY 20
#define TANK_ID 1
#define PADDLE_ID 2

static const double PI = 3.14159265358979323846;

/* Prints the failed call, its status and the library's message, and returns 1. */
static int fail(const char *what, MdbcStatus status) {
    char message[1024];
    size_t len = 0;
    mdbc_last_error_message(message, sizeof message, &len);
    fprintf(stderr, "coupling: %s failed: %s: %s\n", what, mdbc_status_name(status), message);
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
    const double tank[] = {0.0, 0.0, 0.8, 0.0, 0.8, 0.4};
    const double paddle[] = {0.0, 0.4, 0.0, 0.0};
    const double depth = 0.2;
    const double thrust = 0.5 * 1000.0 * 9.81 * depth * depth; /* N/m */
    const double amplitude = 0.005;                             /* m */
    const double omega = 2.0 * PI / 0.2;                        /* rad/s */
    double t = 0.0, fx = 0.0, fy = 0.0, fx0 = 0.0, fy0 = 0.0;
    double sum_fx = 0.0, sum_work = 0.0;
    int step;

    CHECK(mdbc_params_init(&params));
    params.dx = 0.02;

    CHECK(mdbc_geometry_new(&geometry));
    CHECK(mdbc_geometry_add_wall(geometry, tank, 3, 0, MDBC_FLUID_SIDE_LEFT,
                                 MDBC_WALL_CONDITION_NO_SLIP, MDBC_WALL_MOTION_FIXED, TANK_ID));
    CHECK(mdbc_geometry_add_wall(geometry, paddle, 2, 0, MDBC_FLUID_SIDE_LEFT,
                                 MDBC_WALL_CONDITION_NO_SLIP, MDBC_WALL_MOTION_PRESCRIBED,
                                 PADDLE_ID));
    CHECK(mdbc_geometry_add_fluid_rectangle(geometry, 0.0, 0.0, 0.8, depth));
    CHECK(mdbc_solver_new(&params, geometry, &solver));
    mdbc_geometry_free(geometry);
    geometry = NULL;

    /* The still water before the paddle moves: a settling step, then the hydrostatic thrust. */
    CHECK(mdbc_solver_step(solver, &report));
    CHECK(mdbc_solver_wall_force(solver, PADDLE_ID, &fx0, &fy0));
    printf("t %.6f v %.6f fx %.6e fy %.6e (hydrostatic %.6e)\n", report.time, 0.0, fx0, fy0,
           -thrust);
    if (!isfinite(fx0) || !isfinite(fy0) || fabs(fx0 + thrust) > 0.15 * thrust) {
        fprintf(stderr, "coupling: initial force %g N/m, hydrostatic %g N/m\n", fx0, -thrust);
        rc = 1;
        goto done;
    }

    for (step = 1; step <= STEPS; ++step) {
        double v, a;
        CHECK(mdbc_solver_time(solver, &t));
        v = amplitude * omega * cos(omega * t);
        a = -amplitude * omega * omega * sin(omega * t);
        CHECK(mdbc_solver_set_wall_velocity(solver, PADDLE_ID, v, 0.0));
        CHECK(mdbc_solver_step(solver, &report));
        CHECK(mdbc_solver_wall_force(solver, PADDLE_ID, &fx, &fy));
        if (!isfinite(fx) || !isfinite(fy)) {
            fprintf(stderr, "coupling: force not finite at step %d\n", step);
            rc = 1;
            goto done;
        }
        sum_fx += fx;
        sum_work += (fx - fx0) * a;
        if (step % REPORT_EVERY == 0) {
            printf("t %.6f v %.6f fx %.6e fy %.6e\n", report.time, v, fx, fy);
        }
    }
    sum_fx /= STEPS;
    sum_work /= STEPS;
    printf("mean fx %.6e N/m, mean (fx - fx0) a %.6e\n", sum_fx, sum_work);
    if (!(sum_fx < 0.0) || fabs(sum_fx + thrust) > 0.25 * thrust) {
        fprintf(stderr, "coupling: mean force %g N/m, hydrostatic %g N/m\n", sum_fx, -thrust);
        rc = 1;
        goto done;
    }
    if (!(sum_work < 0.0)) {
        fprintf(stderr, "coupling: the dynamic force does not resist the paddle\n");
        rc = 1;
        goto done;
    }
    printf("coupling: %d steps to t = %.4f s, checks passed\n", STEPS + 1, report.time);

done:
    mdbc_geometry_free(geometry);
    mdbc_solver_free(solver);
    return rc;
}
