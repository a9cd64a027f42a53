/* GENERATED FILE -- DO NOT EDIT.
 * Source: symbolic/derivation.py (SymPy derivation of the coefficient blocks), printed by
 * symbolic/codegen_chain.py, and symbolic/chain_runtime.c (normalisation, QR and Jacobi SVD),
 * copied in. Regenerate with `python -m symbolic.codegen`;
 * `python -m symbolic.codegen --check` fails when this file drifts from its sources.
 */

/* The fused Monte Carlo chain of selfcal (Huang, Sun and Hu, "Analysis on the Robustness of
 * Camera Self-calibration in Terms of Conditioning Number", Acta Automatica Sinica 2006,
 * sections 3.3 to 5): coefficient blocks, row normalisation and singular values of A(s) and
 * B(s') for many trials at a time. Inputs are row-major double arrays, trial by trial:
 * F (n, m, 3, 3), e (n, m, 3), s (n, m) for the m pairs (1, k) of A(s); P (n, m, 3, 4),
 * s' (n, m) for the m cameras of B(s'). Singular values come out descending, (n, cols), and
 * for `sv_fixed` those of the matrix without column `fixed`, (n, cols - 1).
 *
 * Compile with GCC or Clang (vector extensions), without floating-point contraction and
 * without -ffast-math: -ffp-contract=off; -fno-math-errno and -fno-trapping-math let sqrt and
 * the selects vectorise and change no value.
 */

#include <float.h>
#include <limits.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>

/* doubles in one vector: one SIMD register of the target */
#if defined(__AVX512F__)
#define SELFCAL_CHAIN_VECTOR 8
#elif defined(__AVX__)
#define SELFCAL_CHAIN_VECTOR 4
#else
#define SELFCAL_CHAIN_VECTOR 2
#endif
/* vectors in one group of trials: independent instruction chains */
#define SELFCAL_CHAIN_UNROLL 3
#define SELFCAL_CHAIN_MAX_COLS 12
#define SELFCAL_CHAIN_MAX_SWEEPS 30
/* a pair is orthogonal when |cos| <= sqrt(n) * this (LAPACK xGESVJ's criterion) */
#define SELFCAL_CHAIN_JACOBI_TOL DBL_EPSILON
#define SELFCAL_CHAIN_OK 0 /* computed */
#define SELFCAL_CHAIN_ZERO_F 1 /* a fundamental matrix is zero */
#define SELFCAL_CHAIN_PURE_TRANSLATION 2 /* a Kruppa block vanishes identically (pure translation) */
#define SELFCAL_CHAIN_ZERO_ROW 3 /* a row of the coefficient matrix is zero */
#define SELFCAL_CHAIN_NOT_FINITE 4 /* an input or a coefficient is not finite */
#define SELFCAL_CHAIN_NO_CONVERGENCE 5 /* the Jacobi sweeps did not converge in 30 sweeps */
#define SELFCAL_CHAIN_BAD_SHAPE 6 /* the matrix is not rows x cols with rows >= cols, 2 <= cols <= 12 */
#define SELFCAL_CHAIN_NO_MEMORY 7 /* the work arrays could not be allocated */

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

#if defined(__GNUC__) && !defined(__clang__)
/* vectors pass between the static functions of this file only: no ABI is involved */
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

/* One double of each of a group's trials (GCC and Clang vector extension: + - * / and
 * comparisons act lane by lane, a scalar operand stands for itself in every lane). */
typedef double chain_vd
    __attribute__((vector_size(SELFCAL_CHAIN_VECTOR * sizeof(double)), aligned(8)));
static const chain_vd chain_zero = {0};

/* L(F) - s R(e), one pair's 6 rows of A(s) (paper eq. (2), appendix),
 * on vector u of a group: in_<arg>[q * SELFCAL_CHAIN_UNROLL + u] is entry q of the
 * argument (F 9, e 3, s 1), out[6 * i + j] entry (i, j). */
static void chain_kruppa_block(const chain_vd *restrict in_F, const chain_vd *restrict in_e, const chain_vd *restrict in_s, int u, chain_vd *restrict out)
{
    const chain_vd F11 = in_F[0 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd F12 = in_F[1 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd F13 = in_F[2 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd F21 = in_F[3 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd F22 = in_F[4 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd F23 = in_F[5 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd F31 = in_F[6 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd F32 = in_F[7 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd F33 = in_F[8 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd e1 = in_e[0 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd e2 = in_e[1 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd e3 = in_e[2 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd s = in_s[0 * SELFCAL_CHAIN_UNROLL + u];
    out[0] = (F11*F11);
    out[1] = 2.0*F11*F12;
    out[2] = 2.0*F11*F13;
    out[3] = (F12*F12) - (e3*e3)*s;
    out[4] = 2.0*F12*F13 + 2.0*e2*e3*s;
    out[5] = (F13*F13) - (e2*e2)*s;
    out[6] = F11*F21;
    out[7] = F11*F22 + F12*F21 + (e3*e3)*s;
    out[8] = F11*F23 + F13*F21 - e2*e3*s;
    out[9] = F12*F22;
    out[10] = F12*F23 + F13*F22 - e1*e3*s;
    out[11] = F13*F23 + e1*e2*s;
    out[12] = F11*F31;
    out[13] = F11*F32 + F12*F31 - e2*e3*s;
    out[14] = F11*F33 + F13*F31 + (e2*e2)*s;
    out[15] = F12*F32 + e1*e3*s;
    out[16] = F12*F33 + F13*F32 - e1*e2*s;
    out[17] = F13*F33;
    out[18] = (F21*F21) - (e3*e3)*s;
    out[19] = 2.0*F21*F22;
    out[20] = 2.0*F21*F23 + 2.0*e1*e3*s;
    out[21] = (F22*F22);
    out[22] = 2.0*F22*F23;
    out[23] = (F23*F23) - (e1*e1)*s;
    out[24] = F21*F31 + e2*e3*s;
    out[25] = F21*F32 + F22*F31 - e1*e3*s;
    out[26] = F21*F33 + F23*F31 - e1*e2*s;
    out[27] = F22*F32;
    out[28] = F22*F33 + F23*F32 + (e1*e1)*s;
    out[29] = F23*F33;
    out[30] = (F31*F31) - (e2*e2)*s;
    out[31] = 2.0*F31*F32 + 2.0*e1*e2*s;
    out[32] = 2.0*F31*F33;
    out[33] = (F32*F32) - (e1*e1)*s;
    out[34] = 2.0*F32*F33;
    out[35] = (F33*F33);
}

/* L - s' R(P), one camera's 6 rows of B(s') (paper eq. (3), (4), appendix),
 * on vector u of a group: in_<arg>[q * SELFCAL_CHAIN_UNROLL + u] is entry q of the
 * argument (P 12, s 1), out[10 * i + j] entry (i, j). */
static void chain_quadric_block(const chain_vd *restrict in_P, const chain_vd *restrict in_s, int u, chain_vd *restrict out)
{
    const chain_vd P11 = in_P[0 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd P12 = in_P[1 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd P13 = in_P[2 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd P14 = in_P[3 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd P21 = in_P[4 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd P22 = in_P[5 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd P23 = in_P[6 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd P24 = in_P[7 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd P31 = in_P[8 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd P32 = in_P[9 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd P33 = in_P[10 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd P34 = in_P[11 * SELFCAL_CHAIN_UNROLL + u];
    const chain_vd s = in_s[0 * SELFCAL_CHAIN_UNROLL + u];
    out[0] = -(P11*P11)*s + 1.0;
    out[1] = -2.0*P11*P12*s;
    out[2] = -2.0*P11*P13*s;
    out[3] = -(P12*P12)*s;
    out[4] = -2.0*P12*P13*s;
    out[5] = -(P13*P13)*s;
    out[6] = -2.0*P11*P14*s;
    out[7] = -2.0*P12*P14*s;
    out[8] = -2.0*P13*P14*s;
    out[9] = -(P14*P14)*s;
    out[10] = -P11*P21*s;
    out[11] = -P11*P22*s - P12*P21*s + 1.0;
    out[12] = -P11*P23*s - P13*P21*s;
    out[13] = -P12*P22*s;
    out[14] = -P12*P23*s - P13*P22*s;
    out[15] = -P13*P23*s;
    out[16] = -P11*P24*s - P14*P21*s;
    out[17] = -P12*P24*s - P14*P22*s;
    out[18] = -P13*P24*s - P14*P23*s;
    out[19] = -P14*P24*s;
    out[20] = -P11*P31*s;
    out[21] = -P11*P32*s - P12*P31*s;
    out[22] = -P11*P33*s - P13*P31*s + 1.0;
    out[23] = -P12*P32*s;
    out[24] = -P12*P33*s - P13*P32*s;
    out[25] = -P13*P33*s;
    out[26] = -P11*P34*s - P14*P31*s;
    out[27] = -P12*P34*s - P14*P32*s;
    out[28] = -P13*P34*s - P14*P33*s;
    out[29] = -P14*P34*s;
    out[30] = -(P21*P21)*s;
    out[31] = -2.0*P21*P22*s;
    out[32] = -2.0*P21*P23*s;
    out[33] = -(P22*P22)*s + 1.0;
    out[34] = -2.0*P22*P23*s;
    out[35] = -(P23*P23)*s;
    out[36] = -2.0*P21*P24*s;
    out[37] = -2.0*P22*P24*s;
    out[38] = -2.0*P23*P24*s;
    out[39] = -(P24*P24)*s;
    out[40] = -P21*P31*s;
    out[41] = -P21*P32*s - P22*P31*s;
    out[42] = -P21*P33*s - P23*P31*s;
    out[43] = -P22*P32*s;
    out[44] = -P22*P33*s - P23*P32*s + 1.0;
    out[45] = -P23*P33*s;
    out[46] = -P21*P34*s - P24*P31*s;
    out[47] = -P22*P34*s - P24*P32*s;
    out[48] = -P23*P34*s - P24*P33*s;
    out[49] = -P24*P34*s;
    out[50] = -(P31*P31)*s;
    out[51] = -2.0*P31*P32*s;
    out[52] = -2.0*P31*P33*s;
    out[53] = -(P32*P32)*s;
    out[54] = -2.0*P32*P33*s;
    out[55] = -(P33*P33)*s + 1.0;
    out[56] = -2.0*P31*P34*s;
    out[57] = -2.0*P32*P34*s;
    out[58] = -2.0*P33*P34*s;
    out[59] = -(P34*P34)*s;
}

/* The fused chain of selfcal's Monte Carlo (paper sections 3.3, 4, 5): per trial, the
 * coefficient blocks of A(s) or B(s') (printed above from the SymPy derivation), the row
 * normalisation (remark 3) and the singular values, for a group of trials at a time.
 *
 * Layout. A chain_vd holds one double of SELFCAL_CHAIN_VECTOR trials (a GCC / Clang vector
 * extension the width of one SIMD register of the target); a group is SELFCAL_CHAIN_UNROLL
 * such vectors, W trials, whose entry (i, j) is the run M[(i * cols + j) * U + u], u < U.
 * The U vectors of a group are independent instruction chains, which hide the latency of
 * the sums, square roots and divisions. Every operation acts lane by lane; no value ever
 * moves between lanes.
 *
 * Singular values. One-sided Jacobi (Hestenes) on the triangular factor of the matrix, the
 * preconditioned scheme of Drmac and Veselic (SIAM J. Matrix Anal. Appl. 29 (2008) 1322-1342,
 * LAPACK's xGEJSV): Householder QR with column pivoting A P = Q R, a second (unpivoted) QR
 * R^T = Q2 R2, then Jacobi rotations on the rows of R2 in cyclic order until every pair is
 * orthogonal to sqrt(n) eps (LAPACK xGESVJ's criterion); the singular values are the rows'
 * norms. Jacobi computes each singular value of A = B D (D diagonal, B with unit columns)
 * with a relative error of about eps * cond(B) (Demmel and Veselic, SIAM J. Matrix Anal.
 * Appl. 13 (1992) 1204-1245), never worse than a backward-stable bidiagonal SVD's
 * eps * sigma_1 / sigma_i.
 *
 * Singular vectors. The same steps with the pivoting, the reflectors and the rotations kept
 * give the thin SVD (chain_svd, selfcal_chain_svd) of the small systems of the image routes
 * (triangulation, resection, the eight-point F, the scale-free Levenberg-Marquardt): LAPACK
 * costs 5 to 40 microseconds a matrix there, most of it per-call overhead. The scale-free
 * residuals of the same Levenberg-Marquardt and their Jacobian (selfcal_chain_scale_free)
 * are plain C, one problem after another.
 *
 * Bits. No floating-point contraction, no reassociation (compile with -ffp-contract=off and
 * without -ffast-math): every value is a fixed sequence of correctly rounded IEEE operations
 * (+ - * / sqrt, frexp, ldexp), so a trial's numbers do not depend on its lane, on the other
 * trials of its group, on the SIMD width or on the CPU. A group keeps sweeping until all its
 * lanes are orthogonal; a lane that is already orthogonal gets the identity rotation (cosine
 * 1, sine 0: x*1 - y*0 and x*0 + y*1 give x and y back), which leaves its values as they were.
 *
 * Range. A matrix that is not row-normalised is scaled by a power of two (exact) so that its
 * largest entry is in [1/2, 1); squared norms then stay normal down to singular values of
 * about 1e-150 of the largest one (rows of norm 1 are in that range already).
 */

#define V SELFCAL_CHAIN_VECTOR
#define U SELFCAL_CHAIN_UNROLL
#define W (U * V)
#define MAXC SELFCAL_CHAIN_MAX_COLS
#define EACH for (u = 0; u < U; ++u)

typedef long long chain_vm __attribute__((vector_size(V * sizeof(double)), aligned(8)));

/* Largest |zeta| whose square is finite; beyond it t = 1 / (2 zeta) to double precision. */
#define CHAIN_ZETA_BIG 1e150

static chain_vd chain_splat(double x) { return chain_zero + x; }

static chain_vd chain_select(chain_vm mask, chain_vd a, chain_vd b)
{
    return (chain_vd)((mask & (chain_vm)a) | (~mask & (chain_vm)b));
}

static chain_vm chain_sign_bit(void) { return (chain_vm){0} + LLONG_MIN; }

static chain_vd chain_abs(chain_vd a) { return (chain_vd)((chain_vm)a & ~chain_sign_bit()); }

/* +1 or -1 with the sign of a (copysign(1, a)) */
static chain_vd chain_sign(chain_vd a)
{
    return (chain_vd)(((chain_vm)a & chain_sign_bit()) | (chain_vm)chain_splat(1.0));
}

static chain_vd chain_max(chain_vd a, chain_vd b) { return chain_select(a > b, a, b); }

static chain_vd chain_sqrt(chain_vd a)
{
    chain_vd r;
    int l;
    for (l = 0; l < V; ++l) {
        r[l] = sqrt(a[l]);
    }
    return r;
}

static int chain_any(chain_vm mask)
{
    long long any = 0;
    int l;
    for (l = 0; l < V; ++l) {
        any |= mask[l];
    }
    return any != 0;
}

/* x - x is 0 exactly for finite x, nan for inf and nan */
static chain_vm chain_not_finite(chain_vd x) { return (x - x) != chain_zero; }

/* Set the status of the group's lanes whose mask is set (the first code of a lane stays). */
static void chain_flag(int *restrict status, const chain_vm *restrict mask, int code)
{
    int u, l;
    EACH {
        for (l = 0; l < V; ++l) {
            if (mask[u][l] && status[u * V + l] == SELFCAL_CHAIN_OK) {
                status[u * V + l] = code;
            }
        }
    }
}

/* Every entry finite; otherwise flag the lane. */
static void chain_check_finite(const chain_vd *restrict M, int size, int *restrict status)
{
    chain_vm bad[U];
    int i, u;
    EACH bad[u] = (chain_vm){0};
    for (i = 0; i < size; ++i) {
        EACH bad[u] |= chain_not_finite(M[i * U + u]);
    }
    chain_flag(status, bad, SELFCAL_CHAIN_NOT_FINITE);
}

/* Remark 3: every row divided by its largest |entry|, then by its 2-norm (the operations of
 * selfcal.row_normalize); a row whose largest entry is below DBL_MIN is flagged. */
static void chain_row_normalize(chain_vd *restrict M, int rows, int cols, int *restrict status)
{
    int i, j, u;
    for (i = 0; i < rows; ++i) {
        chain_vd *row = M + (size_t)i * cols * U;
        chain_vd size[U], sum[U], norm[U];
        chain_vm zero[U];
        EACH {
            size[u] = chain_zero;
            sum[u] = chain_zero;
        }
        for (j = 0; j < cols; ++j) {
            EACH size[u] = chain_max(size[u], chain_abs(row[j * U + u]));
        }
        EACH {
            zero[u] = size[u] < DBL_MIN;
            size[u] = chain_select(zero[u], chain_splat(1.0), size[u]);
        }
        for (j = 0; j < cols; ++j) {
            EACH {
                row[j * U + u] = row[j * U + u] / size[u];
                sum[u] += row[j * U + u] * row[j * U + u];
            }
        }
        EACH norm[u] = chain_select(zero[u], chain_splat(1.0), chain_sqrt(sum[u]));
        for (j = 0; j < cols; ++j) {
            EACH row[j * U + u] = row[j * U + u] / norm[u];
        }
        chain_flag(status, zero, SELFCAL_CHAIN_ZERO_ROW);
    }
}

/* Scale each lane's matrix by 2^-e (exact) so that its largest |entry| is in [1/2, 1); the
 * factor 2^e that undoes it goes to undo. */
static void chain_scale(chain_vd *restrict M, int size, chain_vd *restrict undo)
{
    chain_vd big[U], factor[U];
    int i, u, l;
    EACH big[u] = chain_zero;
    for (i = 0; i < size; ++i) {
        EACH big[u] = chain_max(big[u], chain_abs(M[i * U + u]));
    }
    EACH {
        for (l = 0; l < V; ++l) {
            int e = 0;
            if (big[u][l] > 0.0 && big[u][l] - big[u][l] == 0.0) {
                (void)frexp(big[u][l], &e);
            }
            e = e > 1000 ? 1000 : (e < -1000 ? -1000 : e);
            factor[u][l] = ldexp(1.0, -e);
            undo[u][l] = ldexp(1.0, e);
        }
    }
    for (i = 0; i < size; ++i) {
        EACH M[i * U + u] = M[i * U + u] * factor[u];
    }
}

/* Householder QR of the rows x cols matrix A (rows >= cols, in place), with column pivoting
 * (largest remaining column first, the first of equal ones) when pivot is set; the
 * cols x cols factor R, zeros below the diagonal, goes to R. Column norms are summed afresh
 * at every step (no downdating). Where order is not NULL, order[k] is the column of A that
 * became column k (A P = Q R); where head is not NULL, reflector k of Q = H_0 ... H_{cols-1},
 * H_k = I - v v^T / beta[k], is v = (0, ..., 0, head[k], A(k + 1.., k)) (chain_apply_q). */
static void chain_qr(chain_vd *restrict A, int rows, int cols, int pivot, chain_vd *restrict R,
                     chain_vd *restrict order, chain_vd *restrict head, chain_vd *restrict beta_out)
{
    chain_vd norm2[MAXC * U], w[U];
    int i, j, k, u;
#define A_(i, j) A[((size_t)(i) * cols + (j)) * U + u]
    if (order != NULL) {
        for (j = 0; j < cols; ++j) {
            EACH order[j * U + u] = chain_splat((double)j);
        }
    }
    for (k = 0; k < cols; ++k) {
        const int last = pivot ? cols : k + 1; /* unpivoted: column k's norm only */
        chain_vd x0[U], norm[U], alpha[U], v0[U], beta[U];
        for (j = k; j < last; ++j) {
            chain_vd sum[U];
            EACH sum[u] = chain_zero;
            for (i = k; i < rows; ++i) {
                EACH sum[u] += A_(i, j) * A_(i, j);
            }
            EACH norm2[j * U + u] = sum[u];
        }
        if (pivot) {
            chain_vd best[U], where[U];
            EACH {
                best[u] = norm2[k * U + u];
                where[u] = chain_splat((double)k);
            }
            for (j = k + 1; j < cols; ++j) {
                EACH {
                    const chain_vm larger = norm2[j * U + u] > best[u];
                    best[u] = chain_select(larger, norm2[j * U + u], best[u]);
                    where[u] = chain_select(larger, chain_splat((double)j), where[u]);
                }
            }
            for (j = k + 1; j < cols; ++j) {
                chain_vm swap[U];
                int any = 0;
                EACH {
                    swap[u] = where[u] == (double)j;
                    any |= chain_any(swap[u]);
                }
                if (!any) {
                    continue;
                }
                for (i = 0; i < rows; ++i) {
                    EACH {
                        const chain_vd a = A_(i, k), b = A_(i, j);
                        A_(i, k) = chain_select(swap[u], b, a);
                        A_(i, j) = chain_select(swap[u], a, b);
                    }
                }
                EACH {
                    const chain_vd a = norm2[k * U + u], b = norm2[j * U + u];
                    norm2[k * U + u] = chain_select(swap[u], b, a);
                    norm2[j * U + u] = chain_select(swap[u], a, b);
                }
                if (order != NULL) {
                    EACH {
                        const chain_vd a = order[k * U + u], b = order[j * U + u];
                        order[k * U + u] = chain_select(swap[u], b, a);
                        order[j * U + u] = chain_select(swap[u], a, b);
                    }
                }
            }
        }
        /* reflector I - v v^T / beta, v = x - alpha e_1, beta = |alpha| (|alpha| + |x_1|) */
        EACH {
            x0[u] = A_(k, k);
            norm[u] = chain_sqrt(norm2[k * U + u]);
            alpha[u] = chain_zero - (chain_sign(x0[u]) * norm[u]);
            v0[u] = x0[u] - alpha[u];
            beta[u] = norm[u] * (norm[u] + chain_abs(x0[u]));
            beta[u] = chain_select(beta[u] > chain_zero, beta[u], chain_splat(1.0)); /* v = 0 */
        }
        for (j = k + 1; j < cols; ++j) {
            EACH w[u] = v0[u] * A_(k, j);
            for (i = k + 1; i < rows; ++i) {
                EACH w[u] += A_(i, k) * A_(i, j);
            }
            EACH {
                w[u] = w[u] / beta[u];
                A_(k, j) -= w[u] * v0[u];
            }
            for (i = k + 1; i < rows; ++i) {
                EACH A_(i, j) -= w[u] * A_(i, k);
            }
        }
        EACH A_(k, k) = alpha[u];
        if (head != NULL) {
            EACH {
                head[k * U + u] = v0[u];
                beta_out[k * U + u] = beta[u];
            }
        }
    }
    for (i = 0; i < cols; ++i) {
        for (j = 0; j < cols; ++j) {
            EACH R[(i * cols + j) * U + u] = j >= i ? A_(i, j) : chain_zero;
        }
    }
#undef A_
}

/* One-sided Jacobi on the rows x_j (length n) of an n x n matrix X, in place: sweeps of
 * rotations in cyclic row order until, in one sweep, no pair (i, j) of any lane has
 * (x_i . x_j)^2 > n eps^2 |x_i|^2 |x_j|^2; d[j] = |x_j|^2 on return. Returns the sweeps done
 * (the last one rotates nothing), or SELFCAL_CHAIN_MAX_SWEEPS + 1 when the group did not
 * converge; rotated says which lanes still rotated in the last sweep. Where acc is not NULL,
 * its rows (an n x n matrix) get the same rotations: an identity becomes the orthogonal G
 * with X_out = G X_in. */
static int chain_jacobi(chain_vd *restrict X, int n, chain_vd *restrict d,
                        chain_vm *restrict rotated, chain_vd *restrict acc)
{
    const double tol2 = DBL_EPSILON * DBL_EPSILON * (double)n;
    int i, j, k, u, sweep;
    for (j = 0; j < n; ++j) {
        chain_vd sum[U];
        EACH sum[u] = chain_zero;
        for (k = 0; k < n; ++k) {
            EACH sum[u] += X[(j * n + k) * U + u] * X[(j * n + k) * U + u];
        }
        EACH d[j * U + u] = sum[u];
    }
    for (sweep = 1; sweep <= SELFCAL_CHAIN_MAX_SWEEPS; ++sweep) {
        chain_vm any[U];
        int again = 0;
        EACH any[u] = (chain_vm){0};
        for (i = 0; i < n - 1; ++i) {
            for (j = i + 1; j < n; ++j) {
                chain_vd *xi = X + (size_t)i * n * U, *xj = X + (size_t)j * n * U;
                chain_vd g[U], c[U], s[U], si[U], sj[U];
                chain_vm rot[U];
                int some = 0;
                EACH g[u] = chain_zero;
                for (k = 0; k < n; ++k) {
                    EACH g[u] += xi[k * U + u] * xj[k * U + u];
                }
                EACH {
                    rot[u] = g[u] * g[u] > tol2 * d[i * U + u] * d[j * U + u];
                    some |= chain_any(rot[u]);
                }
                if (!some) {
                    continue;
                }
                /* the rotation that zeroes the off-diagonal of [[d_i, g], [g, d_j]] */
                EACH {
                    const chain_vd di = d[i * U + u], dj = d[j * U + u];
                    const chain_vd gs = chain_select(rot[u], g[u], chain_splat(1.0));
                    const chain_vd zeta = (dj - di) / (2.0 * gs);
                    const chain_vd az = chain_abs(zeta);
                    const chain_vd root = chain_sqrt(1.0 + zeta * zeta);
                    const chain_vd t =
                        chain_select(az > CHAIN_ZETA_BIG, 0.5 / zeta, chain_sign(zeta) / (az + root));
                    const chain_vd cosine = 1.0 / chain_sqrt(1.0 + t * t);
                    s[u] = chain_select(rot[u], cosine * t, chain_zero);
                    c[u] = chain_select(rot[u], cosine, chain_splat(1.0));
                    si[u] = chain_zero;
                    sj[u] = chain_zero;
                    any[u] |= rot[u];
                }
                for (k = 0; k < n; ++k) {
                    EACH {
                        const chain_vd a = xi[k * U + u], b = xj[k * U + u];
                        const chain_vd a1 = c[u] * a - s[u] * b, b1 = s[u] * a + c[u] * b;
                        xi[k * U + u] = a1;
                        xj[k * U + u] = b1;
                        si[u] += a1 * a1;
                        sj[u] += b1 * b1;
                    }
                }
                EACH {
                    d[i * U + u] = si[u];
                    d[j * U + u] = sj[u];
                }
                if (acc != NULL) {
                    chain_vd *gi = acc + (size_t)i * n * U, *gj = acc + (size_t)j * n * U;
                    for (k = 0; k < n; ++k) {
                        EACH {
                            const chain_vd a = gi[k * U + u], b = gj[k * U + u];
                            gi[k * U + u] = c[u] * a - s[u] * b;
                            gj[k * U + u] = s[u] * a + c[u] * b;
                        }
                    }
                }
            }
        }
        EACH {
            rotated[u] = any[u];
            again |= chain_any(any[u]);
        }
        if (!again) {
            return sweep;
        }
    }
    return SELFCAL_CHAIN_MAX_SWEEPS + 1;
}

/* Q y = H_0 (H_1 (... H_{cols-1} y)) for the reflectors chain_qr left in A (rows x cols) and in
 * head, beta: y (rows entries of each lane) in place. */
static void chain_apply_q(const chain_vd *restrict A, int rows, int cols,
                          const chain_vd *restrict head, const chain_vd *restrict beta,
                          chain_vd *restrict y)
{
    int i, k, u;
#define A_(i, j) A[((size_t)(i) * cols + (j)) * U + u]
    for (k = cols - 1; k >= 0; --k) {
        chain_vd w[U];
        EACH w[u] = head[k * U + u] * y[k * U + u];
        for (i = k + 1; i < rows; ++i) {
            EACH w[u] += A_(i, k) * y[i * U + u];
        }
        EACH {
            w[u] = w[u] / beta[k * U + u];
            y[k * U + u] -= w[u] * head[k * U + u];
        }
        for (i = k + 1; i < rows; ++i) {
            EACH y[i * U + u] -= w[u] * A_(i, k);
        }
    }
#undef A_
}

/* The thin SVD A = U diag(sv) V^T of each lane's rows x cols matrix A (rows >= cols, at most
 * MAXC columns), destroyed; A is first scaled by a power of two when `scale` is set (rows of
 * norm 1 need none). From A P = Q R, R^T = Q2 R2 and the rotations G that make the rows of
 * X = G R2 orthogonal (row j of X is sv_j w_j^T): the singular values sv[j * U + u],
 * descending, the rows' norms; where Vt is not NULL, V = P Q2 G^T as Vt[(j * cols + k) * U + u]
 * = V[k, j]; where Um is not NULL too, U = Q [W; 0] as Um[(i * cols + j) * U + u] = U[i, j],
 * a column of zeros for a zero singular value. y is work of rows * U vectors (unused without
 * Vt). The values do not depend on whether the vectors are asked for. Flags a lane that did
 * not converge. Returns the sweeps done. */
static int chain_svd(chain_vd *restrict A, int rows, int cols, int scale, chain_vd *restrict sv,
                     chain_vd *restrict Vt, chain_vd *restrict Um, chain_vd *restrict y,
                     int *restrict status)
{
    chain_vd R[MAXC * MAXC * U], T[MAXC * MAXC * U], X[MAXC * MAXC * U], G[MAXC * MAXC * U];
    chain_vd d[MAXC * U], undo[U], order[MAXC * U];
    chain_vd head[MAXC * U], beta[MAXC * U], head2[MAXC * U], beta2[MAXC * U];
    chain_vm rotated[U];
    const int vectors = Vt != NULL;
    int i, j, k, r, u, sweeps;
    if (scale) {
        chain_scale(A, rows * cols, undo);
    } else {
        EACH undo[u] = chain_splat(1.0);
    }
    chain_qr(A, rows, cols, 1, R, vectors ? order : NULL, vectors ? head : NULL, beta);
    for (i = 0; i < cols; ++i) {
        for (j = 0; j < cols; ++j) {
            EACH T[(i * cols + j) * U + u] = R[(j * cols + i) * U + u];
            for (u = 0; vectors && u < U; ++u) {
                G[(i * cols + j) * U + u] = chain_splat(i == j ? 1.0 : 0.0);
            }
        }
    }
    chain_qr(T, cols, cols, 0, X, NULL, vectors ? head2 : NULL, beta2);
    sweeps = chain_jacobi(X, cols, d, rotated, vectors ? G : NULL);
    if (sweeps > SELFCAL_CHAIN_MAX_SWEEPS) {
        chain_flag(status, rotated, SELFCAL_CHAIN_NO_CONVERGENCE);
    }
    for (j = 0; j < cols; ++j) {
        EACH d[j * U + u] = chain_sqrt(d[j * U + u]);
    }
    /* descending order: bubble passes of compare-exchanges, lane by lane, the rows of G and X
     * with their values when the vectors are asked for */
    for (i = 0; i < cols - 1; ++i) {
        for (j = cols - 1; j > i; --j) {
            EACH {
                const chain_vd a = d[(j - 1) * U + u], b = d[j * U + u];
                const chain_vm larger = a > b;
                d[(j - 1) * U + u] = chain_select(larger, a, b);
                d[j * U + u] = chain_select(larger, b, a);
                for (k = 0; vectors && k < cols; ++k) {
                    chain_vd *gp = G + ((size_t)(j - 1) * cols + k) * U + u;
                    chain_vd *gq = G + ((size_t)j * cols + k) * U + u;
                    chain_vd *xp = X + ((size_t)(j - 1) * cols + k) * U + u;
                    chain_vd *xq = X + ((size_t)j * cols + k) * U + u;
                    const chain_vd g0 = *gp, g1 = *gq, x0 = *xp, x1 = *xq;
                    *gp = chain_select(larger, g0, g1);
                    *gq = chain_select(larger, g1, g0);
                    *xp = chain_select(larger, x0, x1);
                    *xq = chain_select(larger, x1, x0);
                }
            }
        }
    }
    /* undo the scaling: a product with a power of two is exact (or correctly rounded) */
    for (j = 0; j < cols; ++j) {
        EACH sv[j * U + u] = d[j * U + u] * undo[u];
    }
    for (j = 0; vectors && j < cols; ++j) {
        /* column j of V: P Q2 g_j, g_j the row j of G */
        for (k = 0; k < cols; ++k) {
            EACH {
                y[k * U + u] = G[(j * cols + k) * U + u];
                Vt[(j * cols + k) * U + u] = chain_zero;
            }
        }
        chain_apply_q(T, cols, cols, head2, beta2, y);
        for (k = 0; k < cols; ++k) {
            for (r = 0; r < cols; ++r) {
                EACH {
                    chain_vd *out = Vt + ((size_t)j * cols + r) * U + u;
                    *out = chain_select(order[k * U + u] == (double)r, y[k * U + u], *out);
                }
            }
        }
        if (Um == NULL) {
            continue;
        }
        /* column j of U: Q (w_j, 0), w_j the row j of X over its norm */
        for (k = 0; k < cols; ++k) {
            EACH {
                const chain_vm positive = d[j * U + u] > chain_zero;
                const chain_vd norm = chain_select(positive, d[j * U + u], chain_splat(1.0));
                y[k * U + u] = chain_select(positive, X[(j * cols + k) * U + u] / norm, chain_zero);
            }
        }
        for (i = cols; i < rows; ++i) {
            EACH y[i * U + u] = chain_zero;
        }
        chain_apply_q(A, rows, cols, head, beta, y);
        for (i = 0; i < rows; ++i) {
            EACH Um[((size_t)i * cols + j) * U + u] = y[i * U + u];
        }
    }
    return sweeps;
}

/* What the chains share once the group's matrices are built: the checks, the normalisation,
 * the singular values of the matrix and of the matrix without column `fixed`, written for
 * the lanes 0..valid-1 to trial first + l. */
static void chain_finish(chain_vd *restrict M, chain_vd *restrict work, int rows, int cols,
                         int normalize, int fixed, size_t first, int valid,
                         double *restrict sv, double *restrict sv_fixed, int *restrict status,
                         int *restrict sweeps)
{
    chain_vd values[MAXC * U];
    int i, j, l, u, done = 0;
    chain_check_finite(M, rows * cols, status);
    if (normalize) {
        chain_row_normalize(M, rows, cols, status);
    }
    if (sv_fixed != NULL) {
        for (i = 0; i < rows; ++i) {
            int c = 0;
            for (j = 0; j < cols; ++j) {
                if (j != fixed) {
                    EACH work[((size_t)i * (cols - 1) + c) * U + u] =
                        M[((size_t)i * cols + j) * U + u];
                    ++c;
                }
            }
        }
        done = chain_svd(work, rows, cols - 1, !normalize, values, NULL, NULL, NULL, status);
        for (l = 0; l < valid; ++l) {
            for (j = 0; j < cols - 1; ++j) {
                sv_fixed[(first + l) * (cols - 1) + j] = values[j * U + l / V][l % V];
            }
        }
    }
    if (sv != NULL) {
        const int s = chain_svd(M, rows, cols, !normalize, values, NULL, NULL, NULL, status);
        done = s > done ? s : done;
        for (l = 0; l < valid; ++l) {
            for (j = 0; j < cols; ++j) {
                sv[(first + l) * cols + j] = values[j * U + l / V][l % V];
            }
        }
    }
    if (sweeps != NULL) {
        for (l = 0; l < valid; ++l) {
            sweeps[first + l] = done;
        }
    }
}

static int chain_shape_ok(size_t rows, int cols, int fixed, const double *sv_fixed)
{
    if (cols < 2 || cols > MAXC || rows < (size_t)cols) {
        return 0;
    }
    return sv_fixed == NULL || (fixed >= 0 && fixed < cols);
}

static void chain_status_all(size_t n, int *status, int code)
{
    size_t t;
    for (t = 0; t < n; ++t) {
        status[t] = code;
    }
}

/* Trial first + l for lane l; lanes past the end repeat the last trial (real numbers, whose
 * results are not written). */
static size_t chain_trial(size_t first, int l, int valid)
{
    return first + (size_t)(l < valid ? l : valid - 1);
}

void selfcal_chain_kruppa(size_t n, size_t m, const double *F, const double *e,
                          const double *s, int normalize, int fixed,
                          double pure_translation_tol, double *sv, double *sv_fixed,
                          int *status)
{
    const size_t rows = 6 * m;
    const int cols = 6;
    chain_vd *M, *work;
    size_t start;
    if (!chain_shape_ok(rows, cols, fixed, sv_fixed)) {
        chain_status_all(n, status, SELFCAL_CHAIN_BAD_SHAPE);
        return;
    }
    M = (chain_vd *)malloc(rows * cols * U * sizeof(chain_vd));
    work = (chain_vd *)malloc(rows * cols * U * sizeof(chain_vd));
    if (M == NULL || work == NULL) {
        free(M);
        free(work);
        chain_status_all(n, status, SELFCAL_CHAIN_NO_MEMORY);
        return;
    }
    for (start = 0; start < n; start += W) {
        const int valid = n - start < (size_t)W ? (int)(n - start) : W;
        int lane_status[W];
        size_t p;
        int l, q, u;
        for (l = 0; l < W; ++l) {
            lane_status[l] = SELFCAL_CHAIN_OK;
        }
        for (p = 0; p < m; ++p) {
            chain_vd Fl[9 * U], el[3 * U], sl[U], block[36];
            chain_vd fmax[U], emax[U], bmax[U];
            chain_vm zero[U], bad[U], vanish[U];
            for (l = 0; l < W; ++l) {
                const size_t t = chain_trial(start, l, valid) * m + p;
                u = l / V;
                for (q = 0; q < 9; ++q) {
                    Fl[q * U + u][l % V] = F[t * 9 + q];
                }
                for (q = 0; q < 3; ++q) {
                    el[q * U + u][l % V] = e[t * 3 + q];
                }
                sl[u][l % V] = s[t];
            }
            EACH {
                chain_kruppa_block(Fl, el, sl, u, block);
                /* the checks of selfcal.kruppa_matrix, with its operations */
                fmax[u] = chain_zero;
                emax[u] = chain_zero;
                bmax[u] = chain_zero;
                zero[u] = ~(chain_vm){0};
                bad[u] = chain_not_finite(sl[u]);
                for (q = 0; q < 9; ++q) {
                    zero[u] &= Fl[q * U + u] == chain_zero;
                    fmax[u] = chain_max(fmax[u], chain_abs(Fl[q * U + u]));
                    bad[u] |= chain_not_finite(Fl[q * U + u]);
                }
                for (q = 0; q < 3; ++q) {
                    emax[u] = chain_max(emax[u], chain_abs(el[q * U + u]));
                    bad[u] |= chain_not_finite(el[q * U + u]);
                }
                for (q = 0; q < 36; ++q) {
                    bmax[u] = chain_max(bmax[u], chain_abs(block[q]));
                    M[(p * 36 + q) * U + u] = block[q];
                }
                vanish[u] = bmax[u] <= pure_translation_tol * (fmax[u] * fmax[u] +
                                                               chain_abs(sl[u]) * (emax[u] * emax[u]));
            }
            chain_flag(lane_status, bad, SELFCAL_CHAIN_NOT_FINITE);
            chain_flag(lane_status, zero, SELFCAL_CHAIN_ZERO_F);
            chain_flag(lane_status, vanish, SELFCAL_CHAIN_PURE_TRANSLATION);
        }
        chain_finish(M, work, (int)rows, cols, normalize, fixed, start, valid, sv, sv_fixed,
                     lane_status, NULL);
        for (l = 0; l < valid; ++l) {
            status[start + l] = lane_status[l];
        }
    }
    free(M);
    free(work);
}

void selfcal_chain_quadric(size_t n, size_t m, const double *P, const double *s, int normalize,
                           int fixed, double *sv, double *sv_fixed, int *status)
{
    const size_t rows = 6 * m;
    const int cols = 10;
    chain_vd *M, *work;
    size_t start;
    if (!chain_shape_ok(rows, cols, fixed, sv_fixed)) {
        chain_status_all(n, status, SELFCAL_CHAIN_BAD_SHAPE);
        return;
    }
    M = (chain_vd *)malloc(rows * cols * U * sizeof(chain_vd));
    work = (chain_vd *)malloc(rows * cols * U * sizeof(chain_vd));
    if (M == NULL || work == NULL) {
        free(M);
        free(work);
        chain_status_all(n, status, SELFCAL_CHAIN_NO_MEMORY);
        return;
    }
    for (start = 0; start < n; start += W) {
        const int valid = n - start < (size_t)W ? (int)(n - start) : W;
        int lane_status[W];
        size_t p;
        int l, q, u;
        for (l = 0; l < W; ++l) {
            lane_status[l] = SELFCAL_CHAIN_OK;
        }
        for (p = 0; p < m; ++p) {
            chain_vd Pl[12 * U], sl[U], block[60];
            chain_vm bad[U];
            for (l = 0; l < W; ++l) {
                const size_t t = chain_trial(start, l, valid) * m + p;
                u = l / V;
                for (q = 0; q < 12; ++q) {
                    Pl[q * U + u][l % V] = P[t * 12 + q];
                }
                sl[u][l % V] = s[t];
            }
            EACH {
                bad[u] = chain_not_finite(sl[u]);
                for (q = 0; q < 12; ++q) {
                    bad[u] |= chain_not_finite(Pl[q * U + u]);
                }
                chain_quadric_block(Pl, sl, u, block);
                for (q = 0; q < 60; ++q) {
                    M[(p * 60 + q) * U + u] = block[q];
                }
            }
            chain_flag(lane_status, bad, SELFCAL_CHAIN_NOT_FINITE);
        }
        chain_finish(M, work, (int)rows, cols, normalize, fixed, start, valid, sv, sv_fixed,
                     lane_status, NULL);
        for (l = 0; l < valid; ++l) {
            status[start + l] = lane_status[l];
        }
    }
    free(M);
    free(work);
}

/* The thin SVD of n matrices A (n, rows, cols) row-major, taken as they are: sv (n, cols)
 * descending and, where Vt is not NULL, Vt (n, cols, cols) and, where Um is not NULL too,
 * U (n, rows, cols) (chain_svd); the per-matrix status, and the Jacobi sweeps of each
 * matrix's group where sweeps is not NULL. */
void selfcal_chain_svd(size_t n, size_t rows, int cols, const double *A, double *sv,
                       double *Vt, double *Um, int *status, int *sweeps)
{
    chain_vd *M, *Uw, *y;
    size_t start, i;
    if (!chain_shape_ok(rows, cols, 0, NULL)) {
        chain_status_all(n, status, SELFCAL_CHAIN_BAD_SHAPE);
        return;
    }
    if (Vt == NULL) {
        Um = NULL;
    }
    M = (chain_vd *)malloc(rows * cols * U * sizeof(chain_vd));
    Uw = Um == NULL ? NULL : (chain_vd *)malloc(rows * cols * U * sizeof(chain_vd));
    y = Vt == NULL ? NULL : (chain_vd *)malloc(rows * U * sizeof(chain_vd));
    if (M == NULL || (Vt != NULL && y == NULL) || (Um != NULL && Uw == NULL)) {
        free(M);
        free(Uw);
        free(y);
        chain_status_all(n, status, SELFCAL_CHAIN_NO_MEMORY);
        return;
    }
    for (start = 0; start < n; start += W) {
        const int valid = n - start < (size_t)W ? (int)(n - start) : W;
        chain_vd values[MAXC * U], vectors[MAXC * MAXC * U];
        int lane_status[W];
        int l, j, done;
        for (l = 0; l < W; ++l) {
            const size_t t = chain_trial(start, l, valid);
            lane_status[l] = SELFCAL_CHAIN_OK;
            for (i = 0; i < rows * (size_t)cols; ++i) {
                M[i * U + l / V][l % V] = A[t * rows * cols + i];
            }
        }
        chain_check_finite(M, (int)(rows * cols), lane_status);
        done = chain_svd(M, (int)rows, cols, 1, values, Vt == NULL ? NULL : vectors, Uw, y,
                         lane_status);
        for (l = 0; l < valid; ++l) {
            const size_t t = start + l;
            for (j = 0; j < cols; ++j) {
                sv[t * cols + j] = values[j * U + l / V][l % V];
            }
            for (i = 0; Vt != NULL && i < (size_t)cols * cols; ++i) {
                Vt[t * cols * cols + i] = vectors[i * U + l / V][l % V];
            }
            for (i = 0; Um != NULL && i < rows * (size_t)cols; ++i) {
                Um[t * rows * cols + i] = Uw[i * U + l / V][l % V];
            }
            status[t] = lane_status[l];
            if (sweeps != NULL) {
                sweeps[t] = done;
            }
        }
    }
    free(M);
    free(Uw);
    free(y);
}

void selfcal_chain_singular_values(size_t n, size_t rows, int cols, const double *A,
                                   double *sv, int *status, int *sweeps)
{
    selfcal_chain_svd(n, rows, cols, A, sv, NULL, NULL, status, sweeps);
}

/* The scale-free residuals of the self-calibration equations and their Jacobian
 * (selfcal.images._scales.scale_free_residuals, with its operations in its order) for n
 * problems of m equations in c unknowns: v (n, c), L and R (n, m, 6, c) row-major;
 * r (n, m, 6) and, where J is not NULL, J (n, m, 6, c). Per equation k, with W the isometry
 * from vech to the Frobenius norm (1, sqrt 2, sqrt 2, 1, sqrt 2, 1): a = W L_k v, b = W R_k v,
 * r_k = a / |a| - cos b / |b| (NaN where a side vanishes), and
 * J_k = d(a / |a|) - cos d(b / |b|) - (b / |b|) d cos. Plain C, one problem after another. */
void selfcal_chain_scale_free(size_t n, size_t m, int c, const double *v, const double *L,
                              const double *R, double *r, double *J)
{
    const double root2 = sqrt(2.0);
    const double iso[6] = {1.0, root2, root2, 1.0, root2, 1.0};
    size_t p, k;
    int i, j;
    for (p = 0; p < n; ++p) {
        const double *vp = v + p * (size_t)c;
        for (k = 0; k < m; ++k) {
            const size_t block = (p * m + k) * 6;
            const double *Lk = L + block * (size_t)c, *Rk = R + block * (size_t)c;
            double a[6], b[6], ah[6], bh[6], na = 0.0, nb = 0.0, cos = 0.0;
            for (i = 0; i < 6; ++i) {
                double sa = 0.0, sb = 0.0;
                for (j = 0; j < c; ++j) {
                    sa += Lk[i * c + j] * vp[j];
                    sb += Rk[i * c + j] * vp[j];
                }
                a[i] = sa * iso[i];
                b[i] = sb * iso[i];
                na += a[i] * a[i];
                nb += b[i] * b[i];
            }
            na = sqrt(na);
            nb = sqrt(nb);
            for (i = 0; i < 6; ++i) {
                ah[i] = a[i] / na;
                bh[i] = b[i] / nb;
                cos += ah[i] * bh[i];
            }
            for (i = 0; i < 6; ++i) {
                r[block + i] = ah[i] - cos * bh[i];
            }
            if (J == NULL) {
                continue;
            }
            {
                double pa[MAXC], pb[MAXC], dcos[MAXC], dah[6 * MAXC], dbh[6 * MAXC];
                for (j = 0; j < c; ++j) {
                    pa[j] = 0.0;
                    pb[j] = 0.0;
                    for (i = 0; i < 6; ++i) {
                        pa[j] += ah[i] * (Lk[i * c + j] * iso[i]);
                        pb[j] += bh[i] * (Rk[i * c + j] * iso[i]);
                    }
                }
                for (j = 0; j < c; ++j) {
                    double sa = 0.0, sb = 0.0;
                    for (i = 0; i < 6; ++i) {
                        dah[i * c + j] = (Lk[i * c + j] * iso[i] - ah[i] * pa[j]) / na;
                        dbh[i * c + j] = (Rk[i * c + j] * iso[i] - bh[i] * pb[j]) / nb;
                        sa += bh[i] * dah[i * c + j];
                        sb += ah[i] * dbh[i * c + j];
                    }
                    dcos[j] = sa + sb;
                }
                for (i = 0; i < 6; ++i) {
                    for (j = 0; j < c; ++j) {
                        J[(block + i) * (size_t)c + j] =
                            dah[i * c + j] - cos * dbh[i * c + j] - bh[i] * dcos[j];
                    }
                }
            }
        }
    }
}

int selfcal_chain_lanes(void) { return W; }
