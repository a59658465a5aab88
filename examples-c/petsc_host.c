/*
 * A host that uses PETSc itself and mdbc_isph's PETSc backend (a library built with the `petsc`
 * feature; docs/PETSC.md).
 *
 * The host initialises PETSc and puts options of its own into PETSc's global database; then it
 * runs the same coarse still-water tank twice through the C interface, once with the native
 * PPE solver and once with PETSc's (BiCGStab + ILU(0)), and checks that the probes agree, that
 * the library left PETSc initialised and the host's options as they were. After freeing the
 * solvers it solves a small system with PETSc on its own (PETSc is still usable), then calls
 * PetscFinalize. It exits non-zero on any failure.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <petscksp.h>

#include "mdbc_isph.h"

#define STEPS 20
#define TANK_ID 1

static int failures = 0;

#define REQUIRE(cond)                                                                             \
    do {                                                                                          \
        if (!(cond)) {                                                                            \
            fprintf(stderr, "petsc_host: line %d: %s does not hold\n", __LINE__, #cond);          \
            failures++;                                                                           \
        }                                                                                         \
    } while (0)

/* Calls an mdbc function; on failure prints its status and message and counts a failure. */
static int mdbc_ok(MdbcStatus status, const char *call, int line) {
    if (status != MDBC_STATUS_OK) {
        char message[1024];
        size_t len = 0;
        mdbc_last_error_message(message, sizeof message, &len);
        fprintf(stderr, "petsc_host: line %d: %s: %s: %s\n", line, call, mdbc_status_name(status),
                message);
        failures++;
        return 0;
    }
    return 1;
}
#define MDBC(call) mdbc_ok((call), #call, __LINE__)

/* Runs the tank for STEPS steps with the PPE solver `name` and writes the floor pressure at the
 * middle of the tank and the water level there, and the PPE iterations of the last step. */
static int run_tank(const char *name, const char *options, double *p_out, double *eta_out,
                    long long *iterations_out) {
    MdbcParams params;
    MdbcGeometry *geometry = NULL;
    MdbcSolver *solver = NULL;
    MdbcStepReport report;
    const double tank[] = {0.0, 0.5, 0.0, 0.0, 0.6, 0.0, 0.6, 0.5};
    int step, ok = 1;

    ok = ok && MDBC(mdbc_params_init(&params));
    params.dx = 0.02;
    ok = ok && MDBC(mdbc_geometry_new(&geometry));
    ok = ok && MDBC(mdbc_geometry_add_wall(geometry, tank, 4, 0, MDBC_FLUID_SIDE_LEFT,
                                           MDBC_WALL_CONDITION_NO_SLIP, MDBC_WALL_MOTION_FIXED,
                                           TANK_ID));
    ok = ok && MDBC(mdbc_geometry_add_fluid_rectangle(geometry, 0.0, 0.0, 0.6, 0.3));
    ok = ok && MDBC(mdbc_solver_new(&params, geometry, &solver));
    mdbc_geometry_free(geometry);
    ok = ok && MDBC(mdbc_solver_set_linear_solver(solver, name, options));
    for (step = 0; ok && step < STEPS; ++step) {
        ok = MDBC(mdbc_solver_step(solver, &report));
    }
    ok = ok && MDBC(mdbc_solver_pressure_at(solver, 0.3, 0.01, p_out));
    ok = ok && MDBC(mdbc_solver_surface_elevation(solver, 0.3, eta_out));
    if (ok) {
        *iterations_out = (long long)report.ppe_iterations;
    }
    mdbc_solver_free(solver);
    return ok;
}

/* The host's own use of PETSc: a tridiagonal system solved with CG; returns the error norm. */
static PetscErrorCode host_solve(PetscReal *error) {
    const PetscInt n = 50;
    Mat A;
    Vec x, b, exact;
    KSP ksp;
    PetscInt i;
    PetscFunctionBeginUser;
    PetscCall(MatCreateSeqAIJ(PETSC_COMM_SELF, n, n, 3, NULL, &A));
    for (i = 0; i < n; ++i) {
        if (i > 0) PetscCall(MatSetValue(A, i, i - 1, -1.0, INSERT_VALUES));
        PetscCall(MatSetValue(A, i, i, 2.0, INSERT_VALUES));
        if (i + 1 < n) PetscCall(MatSetValue(A, i, i + 1, -1.0, INSERT_VALUES));
    }
    PetscCall(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
    PetscCall(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
    PetscCall(MatCreateVecs(A, &x, &b));
    PetscCall(VecDuplicate(x, &exact));
    PetscCall(VecSet(exact, 1.0));
    PetscCall(MatMult(A, exact, b));
    PetscCall(KSPCreate(PETSC_COMM_SELF, &ksp));
    PetscCall(KSPSetOperators(ksp, A, A));
    PetscCall(KSPSetTolerances(ksp, 1e-12, PETSC_DEFAULT, PETSC_DEFAULT, 200));
    PetscCall(KSPSetFromOptions(ksp));
    PetscCall(KSPSolve(ksp, b, x));
    PetscCall(VecAXPY(x, -1.0, exact));
    PetscCall(VecNorm(x, NORM_2, error));
    PetscCall(KSPDestroy(&ksp));
    PetscCall(VecDestroy(&x));
    PetscCall(VecDestroy(&b));
    PetscCall(VecDestroy(&exact));
    PetscCall(MatDestroy(&A));
    PetscFunctionReturn(0);
}

int main(int argc, char **argv) {
    double p_native = 0.0, eta_native = 0.0, p_petsc = 0.0, eta_petsc = 0.0;
    long long it_native = 0, it_petsc = 0;
    PetscBool initialized = PETSC_FALSE, finalized = PETSC_FALSE, set = PETSC_FALSE;
    char value[64];
    PetscReal error = 1.0;

    if (PetscInitialize(&argc, &argv, NULL, NULL) != 0) {
        fprintf(stderr, "petsc_host: PetscInitialize failed\n");
        return 1;
    }
    /* Options of the host, for its own solvers: the library must neither use nor change them. */
    PetscCall(PetscOptionsSetValue(NULL, "-ksp_type", "cg"));
    PetscCall(PetscOptionsSetValue(NULL, "-pc_type", "jacobi"));

    if (run_tank("native", NULL, &p_native, &eta_native, &it_native) &&
        run_tank("petsc", "", &p_petsc, &eta_petsc, &it_petsc)) {
        printf("native: p %.6f Pa, eta %.6f m, %lld iterations\n", p_native, eta_native,
               it_native);
        printf("petsc:  p %.6f Pa, eta %.6f m, %lld iterations\n", p_petsc, eta_petsc, it_petsc);
        /* Both solve every PPE to a relative residual of 1e-8; over 20 steps of water at rest
         * the probes agree far better than 1e-4 relative (tests/petsc.rs measures the runs). */
        REQUIRE(fabs(p_native - p_petsc) <= 1e-4 * fabs(p_native));
        REQUIRE(fabs(eta_native - eta_petsc) <= 1e-6);
        REQUIRE(p_native > 0.5 * 1000.0 * 9.81 * 0.3 && p_native < 1.5 * 1000.0 * 9.81 * 0.3);
    } else {
        failures++;
    }
    /* A bad options string is an error status, not a crash. */
    {
        MdbcParams params;
        MdbcGeometry *g = NULL;
        MdbcSolver *s = NULL;
        const double tank[] = {0.0, 0.5, 0.0, 0.0, 0.6, 0.0, 0.6, 0.5};
        MDBC(mdbc_params_init(&params));
        params.dx = 0.05;
        MDBC(mdbc_geometry_new(&g));
        MDBC(mdbc_geometry_add_wall(g, tank, 4, 0, MDBC_FLUID_SIDE_LEFT,
                                    MDBC_WALL_CONDITION_NO_SLIP, MDBC_WALL_MOTION_FIXED, TANK_ID));
        MDBC(mdbc_geometry_add_fluid_rectangle(g, 0.0, 0.0, 0.6, 0.3));
        MDBC(mdbc_solver_new(&params, g, &s));
        mdbc_geometry_free(g);
        REQUIRE(mdbc_solver_set_linear_solver(s, "petsc", "-pc_type nonsense") ==
                MDBC_STATUS_INVALID_ARGUMENT);
        mdbc_solver_free(s);
    }

    /* PETSc is as the host left it. */
    PetscCall(PetscInitialized(&initialized));
    PetscCall(PetscFinalized(&finalized));
    REQUIRE(initialized && !finalized);
    PetscCall(PetscOptionsGetString(NULL, NULL, "-ksp_type", value, sizeof value, &set));
    REQUIRE(set && strcmp(value, "cg") == 0);
    PetscCall(PetscOptionsGetString(NULL, NULL, "-pc_type", value, sizeof value, &set));
    REQUIRE(set && strcmp(value, "jacobi") == 0);
    PetscCall(PetscOptionsHasName(NULL, NULL, "-no_signal_handler", &set));
    REQUIRE(!set);

    /* And usable by the host after the library's solvers are gone. */
    PetscCall(host_solve(&error));
    printf("host solve: error %.3e\n", (double)error);
    REQUIRE(error < 1e-8);

    PetscCall(PetscFinalize());
    if (failures) {
        fprintf(stderr, "petsc_host: %d checks failed\n", failures);
        return 1;
    }
    printf("petsc_host: checks passed\n");
    return 0;
}
