// Dense kernels for the small matrices of a step (hotpath/python/small.py's counterparts): an LU with
// partial pivoting and an SVD of a square matrix. Eigen's PartialPivLU and JacobiSVD are written for
// any size; at the sizes here their blocking and 2x2-rotation machinery cost more than the
// arithmetic (measured on the project machine: an 18x18 LU and one solve 2.0 us with Eigen, 1.3 us
// here; a 6x6 SVD with V 6.2 us, 3.2 us here); benchmarks/bench_realtime.py gives the step.
//
// The SVD of a small square matrix (n <= MAXD; the kernels' J_h, A, B: n = 3..6) by one-sided Jacobi
// (Hestenes): the columns of G = M are rotated pairwise until orthogonal, G = M V; the singular values
// are then the column norms and V the accumulated rotations. It computes each singular value to a
// few ulps relative to the largest, as LAPACK's dgesdd the Python kernels use (Demmel and Veselic,
// SIAM J. Matrix Anal. Appl. 13, 1992, for its accuracy). The pairs are visited in round-robin
// rounds of disjoint pairs (the processor overlaps their square roots and divisions); 5-7 sweeps at
// n = 6. tests/test_native_small.py checks it against LAPACK.
#pragma once

#include "robot.hpp"

namespace pctc {

// s = the column norms of the rotated G, descending (ties in column order), and V the columns of W
// in that order (insertion sort: stable, no allocation)
inline void sorted_by_norm(const MatC& G, const MatC& W, VecB& s, MatC* V) {
  const int n = int(G.cols());
  VecB norms(n);
  for (int j = 0; j < n; ++j) norms[j] = G.col(j).norm();
  std::array<int, MAXD> order;
  for (int j = 0; j < n; ++j) {
    int k = j;
    for (; k > 0 && norms[order[k - 1]] < norms[j]; --k) order[k] = order[k - 1];
    order[k] = j;
  }
  s.resize(n);
  for (int j = 0; j < n; ++j) s[j] = norms[order[j]];
  if (V) {
    V->resize(n, n);
    for (int j = 0; j < n; ++j) V->col(j) = W.col(order[j]);
  }
}

// s (n,) descending and, with V non-null, the right singular vectors V (n, n, columns) of M (n, n)
inline void jacobi_svd(const MatC& M, VecB& s, MatC* V) {
  const int n = int(M.cols());
  if (!M.allFinite()) {  // (NaN singular values: the callers' comparisons then take the singular branch)
    s.setConstant(n, NaN);
    if (V) V->setIdentity(n, n);
    return;
  }
  MatC G = M;
  MatC W;
  if (V) W.setIdentity(n, n);
  double* g = G.data();  // (column-major, outer stride n)
  double* w = W.data();
  constexpr double TOL = 4.0 * std::numeric_limits<double>::epsilon();
  // the pairs in round-robin order: each round rotates disjoint column pairs, whose rotation
  // parameters (two square roots and two divisions each) the processor then computes side by side
  const int N = n + (n & 1);  // (odd n: a dummy column N - 1, never rotated)
  std::array<int, MAXD> P, Q;
  std::array<double, MAXD> C, S;
  for (int sweep = 0; sweep < 40; ++sweep) {  // (quadratic convergence: 5-8 sweeps at n = 6)
    bool rotated = false;
    for (int r = 0; r < N - 1; ++r) {
      int np = 0;
      for (int k = 0; k < N / 2; ++k) {
        int p = k == 0 ? r : (r + k) % (N - 1);
        int q = k == 0 ? N - 1 : (r - k + N - 1) % (N - 1);
        if (p > q) std::swap(p, q);
        if (q >= n) continue;
        P[np] = p;
        Q[np] = q;
        ++np;
      }
      int nr = 0;
      for (int k = 0; k < np; ++k) {  // the round's rotations (independent: no shared column)
        const double* gp = g + P[k] * n;
        const double* gq = g + Q[k] * n;
        double a = 0.0, b = 0.0, c_pq = 0.0;
        for (int i = 0; i < n; ++i) {
          a += gp[i] * gp[i];
          b += gq[i] * gq[i];
          c_pq += gp[i] * gq[i];
        }
        if (!(c_pq * c_pq > TOL * TOL * (a * b))) continue;  // orthogonal to working precision (or NaN)
        const double zeta = (b - a) / (2.0 * c_pq);
        const double t = std::copysign(1.0, zeta) / (std::abs(zeta) + std::sqrt(1.0 + zeta * zeta));
        const double c = 1.0 / std::sqrt(1.0 + t * t);
        P[nr] = P[k];
        Q[nr] = Q[k];
        C[nr] = c;
        S[nr] = c * t;
        ++nr;
      }
      // the plane rotation of columns p, q of a (n, n) column-major matrix
      const auto rotate = [n](double* a, int p, int q, double c, double sn) {
        double* ap = a + p * n;
        double* aq = a + q * n;
        for (int i = 0; i < n; ++i) {
          const double x = ap[i], y = aq[i];
          ap[i] = c * x - sn * y;
          aq[i] = sn * x + c * y;
        }
      };
      for (int k = 0; k < nr; ++k) {
        rotate(g, P[k], Q[k], C[k], S[k]);
        if (V) rotate(w, P[k], Q[k], C[k], S[k]);
      }
      rotated = rotated || nr > 0;
    }
    if (!rotated) break;
  }
  sorted_by_norm(G, W, s, V);
}

// the singular values of M (n, n), largest first
inline VecB singular_values(const MatC& M) {
  VecB s;
  jacobi_svd(M, s, nullptr);
  return s;
}

// LU with partial pivoting of a square matrix, P A = L U (LAPACK's dgetf2: the pivot is the first
// entry of largest magnitude in its column; multipliers by division), L unit lower and U upper in one
// matrix, in place; no allocation (fixed-capacity storage)
class SmallLU {
 public:
  SmallLU() = default;
  template <typename M>
  explicit SmallLU(const M& A) { compute(A); }

  // false when a pivot is exactly zero (the factors are still written; solves then give inf or NaN)
  template <typename M>
  bool compute(const M& A) {
    lu_ = A;
    n_ = int(lu_.rows());
    regular_ = true;
    const int n = n_;
    double* a = lu_.data();  // (column-major, outer stride n)
    for (int k = 0; k < n; ++k) {
      double* ck = a + k * n;
      int p = k;
      double big = std::abs(ck[k]);
      for (int i = k + 1; i < n; ++i) {
        const double v = std::abs(ck[i]);
        if (v > big) {  // (the first largest, as idamax)
          big = v;
          p = i;
        }
      }
      piv_[k] = p;
      if (p != k)
        for (int j = 0; j < n; ++j) std::swap(a[j * n + k], a[j * n + p]);
      const double d = ck[k];
      const int r = n - k - 1;
      if (!(d != 0.0)) {  // (a zero or NaN pivot: as dgetf2, the elimination goes on past a zero)
        regular_ = false;
        if (d == 0.0) continue;
      }
      if (r == 0) continue;
      Eigen::Map<Eigen::VectorXd> l(ck + k + 1, r);
      l /= d;
      for (int j = k + 1; j < n; ++j) {  // the trailing block, a column axpy at a time (vectorised)
        double* cj = a + j * n;
        const double u = cj[k];
        if (u != 0.0) Eigen::Map<Eigen::VectorXd>(cj + k + 1, r) -= u * l;
      }
    }
    return regular_;
  }

  // x = A^-1 b in place for one column b (n contiguous values)
  void solve_column(double* x) const {
    const int n = n_;
    const double* a = lu_.data();
    using V = Eigen::Map<Eigen::VectorXd>;
    using CV = Eigen::Map<const Eigen::VectorXd>;
    for (int k = 0; k < n; ++k)
      if (piv_[k] != k) std::swap(x[k], x[piv_[k]]);
    for (int k = 0; k < n - 1; ++k)  // L y = P b (unit diagonal)
      if (x[k] != 0.0) V(x + k + 1, n - k - 1) -= x[k] * CV(a + k * n + k + 1, n - k - 1);
    for (int k = n - 1; k >= 0; --k) {  // U x = y
      x[k] /= a[k * n + k];
      if (k && x[k] != 0.0) V(x, k) -= x[k] * CV(a + k * n, k);
    }
  }

  // X = A^-1 B in place (B: n rows, any number of columns)
  template <typename MB>
  void solve_in_place(MB& X) const {
    if (X.cols() >= 4) {  // (several columns: Eigen's blocked triangular solves are the faster)
      for (int k = 0; k < n_; ++k)
        if (piv_[k] != k) X.row(k).swap(X.row(piv_[k]));
      lu_.template triangularView<Eigen::UnitLower>().solveInPlace(X);
      lu_.template triangularView<Eigen::Upper>().solveInPlace(X);
      return;
    }
    for (Eigen::Index c = 0; c < X.cols(); ++c) {
      if constexpr (!MB::IsRowMajor) {
        solve_column(X.col(c).data());  // (a column-major column: contiguous)
      } else {
        VecB x = X.col(c);
        solve_column(x.data());
        X.col(c) = x;
      }
    }
  }

  template <typename MB>
  MatC solve(const MB& B) const {
    MatC X = B;
    solve_in_place(X);
    return X;
  }

  // the determinant: the product of U's diagonal with the interchanges' sign (numpy.linalg.det)
  double determinant() const {
    double det = 1.0;
    for (int k = 0; k < n_; ++k) det *= (piv_[k] != k ? -1.0 : 1.0) * lu_(k, k);
    return det;
  }

  bool regular() const { return regular_; }

 private:
  MatC lu_;
  std::array<int, MAXD> piv_{};
  int n_ = 0;
  bool regular_ = true;
};

// x with A x = b by LU with partial pivoting (LAPACK dgesv); false when A is exactly singular
// (a zero pivot) or the solution is not finite.
template <typename MA, typename MB, typename MX>
inline bool lu_solve(const MA& A, const MB& b, MX& x) {
  const SmallLU lu(A);
  x = b;
  lu.solve_in_place(x);
  return lu.regular() && x.allFinite();
}

}  // namespace pctc
