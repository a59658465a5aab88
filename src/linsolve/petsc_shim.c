/*
 * C side of the PETSc backend of mdbc_isph (src/linsolve/petsc.rs, docs/PETSC.md).
 *
 * Every PETSc call goes through this file, so that the Rust side never depends on PETSc's macros
 * (PETSC_COMM_SELF is an address in Open MPI and an integer in MPICH), on the layout of its
 * handles or on its inline functions. Each exported function returns a PetscErrorCode (0 on
 * success); while it runs, an error handler of its own records the first message PETSc raises,
 * which mdbc_petsc_last_error() returns afterwards. The host's error handler is back in place
 * when the function returns.
 *
 * The Rust side serialises every call with one process-wide mutex: nothing here is thread-safe.
 */
#include <petscksp.h>

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The types the Rust side assumes (src/linsolve/petsc.rs): checked when the crate is built. */
#if defined(PETSC_USE_COMPLEX)
#error "mdbc_isph needs a real PETSc build (PetscScalar = double), not a complex one"
#endif
_Static_assert(sizeof(PetscInt) == sizeof(int32_t),
               "mdbc_isph assumes 32-bit PetscInt (PETSc configured without --with-64-bit-indices)");
_Static_assert(sizeof(PetscScalar) == sizeof(double), "mdbc_isph assumes PetscScalar = double");
_Static_assert(sizeof(PetscReal) == sizeof(double), "mdbc_isph assumes PetscReal = double");
_Static_assert(sizeof(PetscErrorCode) == sizeof(int), "mdbc_isph assumes PetscErrorCode = int");
_Static_assert(sizeof(PetscBool) == sizeof(int), "mdbc_isph assumes PetscBool of int size");
/* The converged reasons the Rust side names. */
_Static_assert(KSP_DIVERGED_NULL == -2 && KSP_DIVERGED_ITS == -3 && KSP_DIVERGED_DTOL == -4 &&
                   KSP_DIVERGED_BREAKDOWN == -5 && KSP_DIVERGED_BREAKDOWN_BICG == -6 &&
                   KSP_DIVERGED_NONSYMMETRIC == -7 && KSP_DIVERGED_INDEFINITE_PC == -8 &&
                   KSP_DIVERGED_NANORINF == -9 && KSP_DIVERGED_INDEFINITE_MAT == -10 &&
                   KSP_DIVERGED_PC_FAILED == -11,
               "KSPConvergedReason values differ from those src/linsolve/petsc.rs knows");

/* sizeof(PetscInt), for the Rust side to check at run time as well. */
int mdbc_petsc_sizeof_int(void) { return (int)sizeof(PetscInt); }

/* sizeof(PetscScalar), for the Rust side to check at run time as well. */
int mdbc_petsc_sizeof_scalar(void) { return (int)sizeof(PetscScalar); }

/* ---- error messages ------------------------------------------------------------------------ */

static char last_error[2048];

static PetscErrorCode capture_error(MPI_Comm comm, int line, const char *fun, const char *file,
                                    PetscErrorCode n, PetscErrorType p, const char *mess,
                                    void *ctx) {
  (void)comm;
  (void)ctx;
  if (p == PETSC_ERROR_INITIAL && last_error[0] == '\0') {
    const char *text = NULL;
    PetscErrorMessage(n, &text, NULL);
    snprintf(last_error, sizeof last_error, "%s%s%s (PETSc error %d in %s at %s:%d)",
             text ? text : "", (mess && mess[0] && mess[0] != ' ') ? ": " : "",
             (mess && mess[0] != ' ') ? mess : "", (int)n, fun ? fun : "?", file ? file : "?",
             line);
  }
  return n;
}

/* The message of the last failed call (empty when the last call succeeded). */
const char *mdbc_petsc_last_error(void) { return last_error; }

/* Runs CALL with capture_error as the error handler, fills in a generic message when PETSc
 * raised none, and returns its code. */
#define GUARDED(CALL)                                                                          \
  do {                                                                                         \
    PetscErrorCode ierr_;                                                                      \
    last_error[0] = '\0';                                                                      \
    if (PetscPushErrorHandler(capture_error, NULL)) {                                          \
      snprintf(last_error, sizeof last_error, "PETSc could not install an error handler");     \
      return PETSC_ERR_LIB;                                                                    \
    }                                                                                          \
    ierr_ = (CALL);                                                                            \
    PetscPopErrorHandler();                                                                    \
    if (ierr_ && last_error[0] == '\0') {                                                      \
      const char *text_ = NULL;                                                                \
      PetscErrorMessage(ierr_, &text_, NULL);                                                  \
      snprintf(last_error, sizeof last_error, "%s (PETSc error %d)", text_ ? text_ : "PETSc",  \
               (int)ierr_);                                                                    \
    }                                                                                          \
    return ierr_;                                                                              \
  } while (0)

/* ---- initialisation ------------------------------------------------------------------------ */

static int initialised_here = 0;

/* Writes whether PETSc is initialised, whether it has been finalised, and whether this library
 * initialised it. Never fails. */
void mdbc_petsc_state(int *initialized, int *finalized, int *by_library) {
  PetscBool i = PETSC_FALSE, f = PETSC_FALSE;
  PetscInitialized(&i);
  PetscFinalized(&f);
  *initialized = i ? 1 : 0;
  *finalized = f ? 1 : 0;
  *by_library = initialised_here;
}

static void finalize_at_exit(void) {
  PetscBool i = PETSC_FALSE, f = PETSC_FALSE;
  PetscInitialized(&i);
  PetscFinalized(&f);
  if (initialised_here && i && !f) PetscFinalize();
}

/* Initialises PETSc unless the host has (a no-op then) and, when it initialised it, registers
 * PetscFinalize to run at process exit. PETSc installs no signal handler of its own. */
int mdbc_petsc_initialize(void) {
  PetscBool i = PETSC_FALSE, f = PETSC_FALSE;
  PetscErrorCode ierr;
  last_error[0] = '\0';
  PetscInitialized(&i);
  if (i) return 0;
  PetscFinalized(&f);
  if (f) {
    snprintf(last_error, sizeof last_error,
             "PETSc has been finalised in this process and cannot be initialised again");
    return PETSC_ERR_ORDER;
  }
  /* Options may be set before PetscInitialize: keep PETSc's signal handler out of the host's
   * process, and no report of unused options at exit. */
  ierr = PetscOptionsSetValue(NULL, "-no_signal_handler", NULL);
  if (!ierr) ierr = PetscOptionsSetValue(NULL, "-options_left", "0");
  if (!ierr) ierr = PetscInitializeNoArguments();
  if (ierr) {
    snprintf(last_error, sizeof last_error, "PetscInitialize failed (PETSc error %d)", (int)ierr);
    return ierr;
  }
  initialised_here = 1;
  atexit(finalize_at_exit);
  return 0;
}

/* ---- the solver ---------------------------------------------------------------------------- */

/* One KSP with its matrix, vectors and private options database. */
typedef struct mdbc_ksp {
  KSP ksp;
  Mat A;
  Vec b, x;
  PetscInt n;
  PetscOptions options;
  double rtol;
  PetscInt maxit;
} mdbc_ksp;

/* The private options database is the default one while any PETSc call of a backend runs, so
 * objects that PETSc creates inside (multigrid levels, sub-KSPs) read it too; the host's global
 * database is neither read nor changed. */
#define WITH_OPTIONS(H, CALL)                                                                  \
  do {                                                                                         \
    PetscErrorCode e_;                                                                         \
    PetscCall(PetscOptionsPush((H)->options));                                                 \
    e_ = (CALL);                                                                               \
    PetscCall(PetscOptionsPop());                                                              \
    PetscCall(e_);                                                                             \
  } while (0)

static PetscErrorCode ksp_configure(mdbc_ksp *h, double rtol, PetscInt maxit) {
  PC pc;
  PetscBool side_set = PETSC_FALSE, norm_set = PETSC_FALSE, right = PETSC_FALSE;
  PetscBool preonly = PETSC_FALSE;
  PetscFunctionBeginUser;
  PetscCall(KSPCreate(PETSC_COMM_SELF, &h->ksp));
  PetscCall(PetscObjectSetOptions((PetscObject)h->ksp, h->options));
  /* The paper's choice, before the options: BiCGStab with ILU(0). */
  PetscCall(KSPSetType(h->ksp, KSPBCGS));
  PetscCall(KSPGetPC(h->ksp, &pc));
  PetscCall(PetscObjectSetOptions((PetscObject)pc, h->options));
  PetscCall(PCSetType(pc, PCILU));
  PetscCall(KSPSetTolerances(h->ksp, rtol, PETSC_DEFAULT, PETSC_DEFAULT, maxit));
  PetscCall(KSPSetInitialGuessNonzero(h->ksp, PETSC_TRUE));
  PetscCall(KSPSetFromOptions(h->ksp));
  /* Preconditioned from the right and converged on the true (unpreconditioned) residual
   * relative to |b|, as the native solver, for the Krylov methods that support it, unless the
   * options chose the side or the norm. Other methods keep PETSc's default; the Rust side checks
   * the true residual after every solve either way. */
  PetscCall(PetscOptionsHasName(h->options, NULL, "-ksp_pc_side", &side_set));
  PetscCall(PetscOptionsHasName(h->options, NULL, "-ksp_norm_type", &norm_set));
  PetscCall(PetscObjectTypeCompareAny((PetscObject)h->ksp, &right, KSPBCGS, KSPBCGSL, KSPGMRES,
                                      KSPFGMRES, KSPLGMRES, ""));
  if (right && !side_set && !norm_set) {
    PetscCall(KSPSetPCSide(h->ksp, PC_RIGHT));
    PetscCall(KSPSetNormType(h->ksp, KSP_NORM_UNPRECONDITIONED));
  }
  /* A direct solve (-ksp_type preonly -pc_type lu) takes no initial guess. */
  PetscCall(PetscObjectTypeCompare((PetscObject)h->ksp, KSPPREONLY, &preonly));
  if (preonly) PetscCall(KSPSetInitialGuessNonzero(h->ksp, PETSC_FALSE));
  PetscFunctionReturn(0);
}

static PetscErrorCode ksp_create(const char *options, double rtol, PetscInt maxit, mdbc_ksp *h) {
  PetscFunctionBeginUser;
  h->rtol = rtol;
  h->maxit = maxit;
  PetscCall(PetscOptionsCreate(&h->options));
  PetscCall(PetscOptionsInsertString(h->options, options));
  WITH_OPTIONS(h, ksp_configure(h, rtol, maxit));
  PetscFunctionReturn(0);
}

static PetscErrorCode ksp_destroy(mdbc_ksp *h) {
  PetscFunctionBeginUser;
  PetscCall(KSPDestroy(&h->ksp));
  PetscCall(MatDestroy(&h->A));
  PetscCall(VecDestroy(&h->b));
  PetscCall(VecDestroy(&h->x));
  PetscCall(PetscOptionsDestroy(&h->options));
  PetscFunctionReturn(0);
}

static PetscErrorCode ksp_create_guarded(const char *options, double rtol, PetscInt maxit,
                                         mdbc_ksp *h) {
  PetscErrorCode ierr = ksp_create(options, rtol, maxit, h);
  if (ierr) {
    /* Keep the first message; the clean-up may raise others. */
    char saved[sizeof last_error];
    memcpy(saved, last_error, sizeof saved);
    ksp_destroy(h);
    memcpy(last_error, saved, sizeof saved);
  }
  return ierr;
}

/* Creates a solver: BiCGStab + ILU(0), tolerance rtol, at most maxit iterations, then the PETSc
 * options in `options` (a command-line style string, may be empty). On failure *out is NULL. */
int mdbc_ksp_create(const char *options, double rtol, int maxit, mdbc_ksp **out) {
  mdbc_ksp *h = calloc(1, sizeof *h);
  PetscErrorCode ierr;
  *out = NULL;
  if (!h) {
    snprintf(last_error, sizeof last_error, "out of memory");
    return PETSC_ERR_MEM;
  }
  last_error[0] = '\0';
  if (PetscPushErrorHandler(capture_error, NULL)) {
    free(h);
    snprintf(last_error, sizeof last_error, "PETSc could not install an error handler");
    return PETSC_ERR_LIB;
  }
  ierr = ksp_create_guarded(options ? options : "", rtol, (PetscInt)maxit, h);
  PetscPopErrorHandler();
  if (ierr) {
    if (last_error[0] == '\0') snprintf(last_error, sizeof last_error, "PETSc error %d", ierr);
    free(h);
    return ierr;
  }
  *out = h;
  return 0;
}

/* Destroys a solver (NULL is a no-op). */
int mdbc_ksp_destroy(mdbc_ksp *h) {
  PetscErrorCode ierr;
  if (!h) return 0;
  last_error[0] = '\0';
  if (PetscPushErrorHandler(capture_error, NULL)) return PETSC_ERR_LIB;
  ierr = ksp_destroy(h);
  PetscPopErrorHandler();
  free(h);
  return ierr;
}

static PetscErrorCode set_matrix(mdbc_ksp *h, PetscInt n, PetscInt *ia, PetscInt *ja,
                                 PetscScalar *va) {
  Mat A;
  PetscFunctionBeginUser;
  PetscCall(MatCreateSeqAIJWithArrays(PETSC_COMM_SELF, n, n, ia, ja, va, &A));
  /* A new pattern: a new KSP from the same options. KSPReset is not enough: multigrid keeps
   * the sizes of its levels' operators through it. */
  if (h->A) {
    PetscCall(KSPDestroy(&h->ksp));
    WITH_OPTIONS(h, ksp_configure(h, h->rtol, h->maxit));
  }
  PetscCall(KSPSetOperators(h->ksp, A, A));
  PetscCall(MatDestroy(&h->A));
  h->A = A;
  if (n != h->n || !h->b) {
    PetscCall(VecDestroy(&h->b));
    PetscCall(VecDestroy(&h->x));
    PetscCall(MatCreateVecs(A, &h->x, &h->b));
    h->n = n;
  }
  PetscFunctionReturn(0);
}

/* Gives the solver a new matrix of n rows in CSR form. The three arrays are borrowed: they must
 * stay valid and unchanged until the next mdbc_ksp_set_matrix or mdbc_ksp_destroy (column
 * indices sorted within each row). */
int mdbc_ksp_set_matrix(mdbc_ksp *h, int n, int *ia, int *ja, double *va) {
  GUARDED(set_matrix(h, (PetscInt)n, (PetscInt *)ia, (PetscInt *)ja, (PetscScalar *)va));
}

static PetscErrorCode update_values(mdbc_ksp *h, const PetscScalar *va, PetscInt nnz) {
  PetscScalar *a;
  PetscFunctionBeginUser;
  PetscCheck(h->A, PETSC_COMM_SELF, PETSC_ERR_ORDER, "no matrix yet");
  PetscCall(MatSeqAIJGetArrayWrite(h->A, &a));
  memcpy(a, va, (size_t)nnz * sizeof *a);
  PetscCall(MatSeqAIJRestoreArrayWrite(h->A, &a));
  PetscCall(MatAssemblyBegin(h->A, MAT_FINAL_ASSEMBLY));
  PetscCall(MatAssemblyEnd(h->A, MAT_FINAL_ASSEMBLY));
  /* Tells the KSP that its operator changed: the next KSPSetUp redoes the numeric part of the
   * preconditioner (the matrix's state says the pattern is the same). */
  PetscCall(KSPSetOperators(h->ksp, h->A, h->A));
  PetscFunctionReturn(0);
}

/* Copies nnz new values (same pattern) into the matrix. */
int mdbc_ksp_update_values(mdbc_ksp *h, const double *va, int nnz) {
  GUARDED(update_values(h, (const PetscScalar *)va, (PetscInt)nnz));
}

static PetscErrorCode setup(mdbc_ksp *h) {
  PetscFunctionBeginUser;
  WITH_OPTIONS(h, KSPSetUp(h->ksp));
  PetscFunctionReturn(0);
}

/* Builds the preconditioner of the current matrix (when it changed). */
int mdbc_ksp_setup(mdbc_ksp *h) { GUARDED(setup(h)); }

static PetscErrorCode copy_in(Vec v, const double *src, PetscInt n) {
  PetscScalar *a;
  PetscFunctionBeginUser;
  PetscCall(VecGetArrayWrite(v, &a));
  memcpy(a, src, (size_t)n * sizeof *a);
  PetscCall(VecRestoreArrayWrite(v, &a));
  PetscFunctionReturn(0);
}

static PetscErrorCode solve(mdbc_ksp *h, double rtol, PetscInt maxit, const double *b, double *x,
                            int *its, int *reason) {
  const PetscScalar *a;
  PetscInt it = 0;
  KSPConvergedReason r = KSP_CONVERGED_ITERATING;
  PetscFunctionBeginUser;
  PetscCheck(h->A, PETSC_COMM_SELF, PETSC_ERR_ORDER, "no matrix yet");
  PetscCall(copy_in(h->b, b, h->n));
  PetscCall(copy_in(h->x, x, h->n));
  PetscCall(KSPSetTolerances(h->ksp, rtol, PETSC_DEFAULT, PETSC_DEFAULT, maxit));
  WITH_OPTIONS(h, KSPSolve(h->ksp, h->b, h->x));
  PetscCall(KSPGetIterationNumber(h->ksp, &it));
  PetscCall(KSPGetConvergedReason(h->ksp, &r));
  PetscCall(VecGetArrayRead(h->x, &a));
  memcpy(x, a, (size_t)h->n * sizeof *x);
  PetscCall(VecRestoreArrayRead(h->x, &a));
  *its = (int)it;
  *reason = (int)r;
  PetscFunctionReturn(0);
}

/* Solves A x = b from the guess in x with tolerance rtol and at most maxit iterations; writes the
 * iterations and the KSPConvergedReason. A diverged solve is not an error here: the reason says
 * it. */
int mdbc_ksp_solve(mdbc_ksp *h, double rtol, int maxit, const double *b, double *x, int *its,
                   int *reason) {
  GUARDED(solve(h, rtol, (PetscInt)maxit, b, x, its, reason));
}

/* The KSP and PC type names (static strings owned by PETSc, valid while the solver lives). */
int mdbc_ksp_types(mdbc_ksp *h, const char **ksp_type, const char **pc_type) {
  PC pc;
  KSPType kt = NULL;
  PCType pt = NULL;
  PetscErrorCode ierr;
  last_error[0] = '\0';
  ierr = KSPGetType(h->ksp, &kt);
  if (!ierr) ierr = KSPGetPC(h->ksp, &pc);
  if (!ierr) ierr = PCGetType(pc, &pt);
  *ksp_type = kt ? kt : "";
  *pc_type = pt ? pt : "";
  return ierr;
}

/* Why the preconditioner failed, as PETSc names it (a static string), after a solve that ended
 * with KSP_DIVERGED_PC_FAILED. */
const char *mdbc_ksp_pc_failed_reason(mdbc_ksp *h) {
  PC pc;
  PCFailedReason r = PC_NOERROR;
  if (KSPGetPC(h->ksp, &pc) || PCGetFailedReason(pc, &r)) return "unknown";
  if ((int)r < 0 || r > PC_SUBPC_ERROR) return "unknown";
  return PCFailedReasons[r];
}

/* How many options of the private database no PETSc object has read so far; their names,
 * separated by spaces, are copied (NUL-terminated, maybe truncated) into names[cap]. */
int mdbc_ksp_unused_options(mdbc_ksp *h, int *count, char *names, int cap) {
  PetscInt n = 0, k;
  char **left = NULL, **values = NULL;
  size_t used = 0;
  PetscErrorCode ierr;
  last_error[0] = '\0';
  if (cap > 0) names[0] = '\0';
  ierr = PetscOptionsLeftGet(h->options, &n, &left, &values);
  if (ierr) return ierr;
  *count = (int)n;
  for (k = 0; k < n && cap > 0 && used + 1 < (size_t)cap; k++) {
    int w = snprintf(names + used, (size_t)cap - used, "%s%s", k ? " " : "", left[k]);
    if (w < 0) break;
    used += (size_t)w;
  }
  return PetscOptionsLeftRestore(h->options, &n, &left, &values);
}
