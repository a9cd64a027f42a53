# GENERATED FILE -- DO NOT EDIT.
# Source: symbolic/derivation.py (SymPy derivation of the coefficient blocks) and symbolic/chain_runtime.c,
# printed by symbolic/codegen_chain.py. Regenerate with `python -m symbolic.codegen`;
# `python -m symbolic.codegen --check` fails when this file drifts from the derivation.
"""The fused Monte Carlo chain: its C source (chain.c), the cffi declarations of its
functions and the constants it was printed with."""

SOURCE_NAME = 'chain.c'
MAX_COLS = 12
MAX_SWEEPS = 30

CDEF = """\
int selfcal_chain_lanes(void);
void selfcal_chain_kruppa(size_t n, size_t m, const double *F, const double *e,
                          const double *s, int normalize, int fixed,
                          double pure_translation_tol, double *sv, double *sv_fixed,
                          int *status);
void selfcal_chain_quadric(size_t n, size_t m, const double *P, const double *s, int normalize,
                           int fixed, double *sv, double *sv_fixed, int *status);
void selfcal_chain_singular_values(size_t n, size_t rows, int cols, const double *A,
                                   double *sv, int *status, int *sweeps);
void selfcal_chain_svd(size_t n, size_t rows, int cols, const double *A, double *sv,
                       double *Vt, double *Um, int *status, int *sweeps);
void selfcal_chain_scale_free(size_t n, size_t m, int c, const double *v, const double *L,
                              const double *R, double *r, double *J);
"""

#: status code -> what it means
STATUS = {
    0: 'computed',
    1: 'a fundamental matrix is zero',
    2: 'a Kruppa block vanishes identically (pure translation)',
    3: 'a row of the coefficient matrix is zero',
    4: 'an input or a coefficient is not finite',
    5: 'the Jacobi sweeps did not converge in 30 sweeps',
    6: 'the matrix is not rows x cols with rows >= cols, 2 <= cols <= 12',
    7: 'the work arrays could not be allocated',
}

OK = 0
ZERO_F = 1
PURE_TRANSLATION = 2
ZERO_ROW = 3
NOT_FINITE = 4
NO_CONVERGENCE = 5
BAD_SHAPE = 6
NO_MEMORY = 7
