#include "linear_solver.hpp"

#include <cholmod.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace cast::graph::internal {
namespace {

static_assert(std::is_same_v<SuiteSparse_long, std::int64_t>,
              "BlockSystem stores CSC indices as std::int64_t for cholmod_l_*");

// cholmod_l_start / cholmod_l_finish around one cholmod_common.
class CholmodCommon {
 public:
  CholmodCommon() {
    cholmod_l_start(&common_);
    common_.print = 0;  // we report through return values and exceptions, never stdout
  }
  ~CholmodCommon() { cholmod_l_finish(&common_); }
  CholmodCommon(const CholmodCommon&) = delete;
  CholmodCommon& operator=(const CholmodCommon&) = delete;
  cholmod_common* get() { return &common_; }

 private:
  cholmod_common common_{};
};

[[noreturn]] void fail(const char* what, const cholmod_common& common) {
  throw std::runtime_error(std::string("CHOLMOD ") + what + " failed (status " +
                           std::to_string(common.status) + ")");
}

class CholmodSolver final : public LinearSolver {
 public:
  CholmodSolver(const BlockSystem& system, const CholmodOptions& options) : system_(system) {
    cholmod_common* c = common_.get();
    c->nmethods = 1;
    c->method[0].ordering =
        options.ordering == CholmodOptions::Ordering::kNatural ? CHOLMOD_NATURAL : CHOLMOD_AMD;
    // Postordering the elimination tree would permute a natural ordering.
    c->postorder = options.ordering == CholmodOptions::Ordering::kNatural ? 0 : 1;
    c->supernodal = options.factorization == CholmodOptions::Factorization::kSimplicial
                        ? CHOLMOD_SIMPLICIAL
                        : CHOLMOD_SUPERNODAL;
    c->final_ll = options.simplicial_ll ? 1 : 0;

    const auto n = static_cast<std::size_t>(system.dimension());
    matrix_.nrow = n;
    matrix_.ncol = n;
    matrix_.nzmax = static_cast<std::size_t>(system.nonZeros());
    matrix_.p = const_cast<std::int64_t*>(system.columnStarts().data());
    matrix_.i = const_cast<std::int64_t*>(system.rowIndices().data());
    matrix_.nz = nullptr;
    matrix_.x = nullptr;
    matrix_.z = nullptr;
    matrix_.stype = 1;  // upper triangle; the lower halves of diagonal blocks are ignored
    matrix_.itype = CHOLMOD_LONG;
    matrix_.xtype = CHOLMOD_PATTERN;
    matrix_.dtype = CHOLMOD_DOUBLE;
    matrix_.sorted = 1;
    matrix_.packed = 1;
    factor_ = cholmod_l_analyze(&matrix_, c);
    if (factor_ == nullptr) fail("analyze", *c);
    matrix_.xtype = CHOLMOD_REAL;

    rhs_.nrow = n;
    rhs_.ncol = 1;
    rhs_.nzmax = n;
    rhs_.d = n;
    rhs_.x = nullptr;
    rhs_.z = nullptr;
    rhs_.xtype = CHOLMOD_REAL;
    rhs_.dtype = CHOLMOD_DOUBLE;
  }

  ~CholmodSolver() override {
    cholmod_common* c = common_.get();
    cholmod_l_free_factor(&factor_, c);
    cholmod_l_free_dense(&x_, c);
    cholmod_l_free_dense(&y_, c);
    cholmod_l_free_dense(&e_, c);
  }

  bool factorize(const Eigen::VectorXd& values) override {
    cholmod_common* c = common_.get();
    matrix_.x = const_cast<double*>(values.data());  // read only
    const int ok = cholmod_l_factorize(&matrix_, factor_, c);
    matrix_.x = nullptr;
    if (c->status == CHOLMOD_NOT_POSDEF) return false;
    if (!ok || c->status < CHOLMOD_OK) fail("factorize", *c);
    if (factor_->minor < factor_->n) return false;
    // Simplicial LDL^T only stops on an exactly zero pivot; require D > 0 (positive definite).
    if (!factor_->is_super && !factor_->is_ll) {
      const auto* Lp = static_cast<const std::int64_t*>(factor_->p);
      const auto* Lx = static_cast<const double*>(factor_->x);
      for (std::size_t j = 0; j < factor_->n; ++j) {
        const double d = Lx[Lp[j]];
        if (!(d > 0.0) || !std::isfinite(d)) return false;
      }
    }
    return true;
  }

  void solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    cholmod_common* c = common_.get();
    rhs_.x = const_cast<double*>(b.data());  // read only
    // solve2 keeps x_, y_ and e_ between calls: no allocation per iteration.
    const int ok = cholmod_l_solve2(CHOLMOD_A, factor_, &rhs_, nullptr, &x_, nullptr, &y_, &e_, c);
    rhs_.x = nullptr;
    if (!ok || c->status < CHOLMOD_OK) fail("solve", *c);
    x = Eigen::Map<const Eigen::VectorXd>(static_cast<const double*>(x_->x), system_.dimension());
  }

 private:
  const BlockSystem& system_;
  CholmodCommon common_;  // destroyed after ~CholmodSolver() freed the objects below
  cholmod_sparse matrix_{};
  cholmod_dense rhs_{};
  cholmod_factor* factor_ = nullptr;
  cholmod_dense* x_ = nullptr;
  cholmod_dense* y_ = nullptr;
  cholmod_dense* e_ = nullptr;
};

}  // namespace

std::unique_ptr<LinearSolver> makeCholmodSolver(const BlockSystem& system,
                                                const CholmodOptions& options) {
  return std::make_unique<CholmodSolver>(system, options);
}

}  // namespace cast::graph::internal
