// The design cache (q_filter.hpp, "Design cache"): a cached filter is bit-identical to
// one designed afresh, the key holds every field, a retuned copy leaves the prototype
// alone, the table is bounded, and concurrent construction is safe.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "quadrobust/filters/q_filter.hpp"

namespace quadrobust {
namespace {

constexpr double kDt = 1e-3;

// Switches the cache on (cleared) for a test and back to its default afterwards.
class CacheScope {
 public:
  CacheScope() {
    QFilterDesignCache::set_enabled(true);
    QFilterDesignCache::clear();
  }
  ~CacheScope() {
    QFilterDesignCache::set_enabled(true);
    QFilterDesignCache::clear();
  }
};

QFilter uncached(const QFilterParams& p, double dt, bool derivative) {
  QFilterDesignCache::set_enabled(false);
  QFilter f(p, dt, derivative);
  QFilterDesignCache::set_enabled(true);
  return f;
}

// 200 outputs for a fixed input, then 50 after reset(0.7).
std::vector<double> outputs(QFilter f) {
  std::vector<double> y;
  for (int n = 0; n < 200; ++n) y.push_back(f.update(std::sin(0.37 * n) + 0.01 * n));
  f.reset(0.7);
  for (int n = 0; n < 50; ++n) y.push_back(f.update(std::cos(0.11 * n)));
  for (double w : {0.0, 3.0, 40.0, 500.0}) {
    y.push_back(f.discrete_response(w).real());
    y.push_back(f.discrete_response(w).imag());
  }
  return y;
}

// Bitwise equality (EXPECT_EQ on doubles, plus the bits for -0.0 / NaN).
void expect_identical(const std::vector<double>& a, const std::vector<double>& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(std::memcmp(&a[i], &b[i], sizeof(double)), 0) << what << " entry " << i << ": " << a[i] << " vs " << b[i];
  }
}

std::vector<QFilterParams> designs() {
  std::vector<QFilterParams> out;
  QFilterParams p;
  out.push_back(p);  // classical
  p.n_bandpass = 5;
  p.bandwidth = 30.0;
  p.lower_corner_floor = 1.0;
  out.push_back(p);  // the hover preset's position Q
  p.kind = QFilterKind::notch;
  p.bandwidth = 20.0;
  p.lower_corner_floor = 0.0;
  out.push_back(p);
  QFilterParams b;
  b.kind = QFilterKind::binomial;
  b.order = 4;
  out.push_back(b);
  QFilterParams tf;
  tf.kind = QFilterKind::transfer_function;
  tf.numerator = {3.0, 50.0};
  tf.denominator = {1.0, 8.0, 60.0, 50.0};
  out.push_back(tf);
  return out;
}

TEST(QFilterDesignCache, CachedFiltersAreBitIdenticalToFreshDesigns) {
  CacheScope scope;
  for (const QFilterParams& p : designs()) {
    for (bool derivative : {false, true}) {
      const std::string what = std::string(to_string(p.kind)) + (derivative ? " s Q" : " Q");
      const std::vector<double> fresh = outputs(uncached(p, kDt, derivative));
      const QFilterCacheStats s0 = QFilterDesignCache::stats();
      const QFilter miss(p, kDt, derivative);
      const QFilterCacheStats s1 = QFilterDesignCache::stats();
      const QFilter hit(p, kDt, derivative);
      const QFilterCacheStats s2 = QFilterDesignCache::stats();
      EXPECT_EQ(s1.misses, s0.misses + 1) << what;
      EXPECT_EQ(s2.hits, s1.hits + 1) << what;
      EXPECT_EQ(s2.misses, s1.misses) << what;
      expect_identical(outputs(miss), fresh, what + " (designed, stored)");
      expect_identical(outputs(hit), fresh, what + " (from the cache)");
    }
  }
}

TEST(QFilterDesignCache, KeyHoldsEveryField) {
  CacheScope scope;
  QFilterParams thesis;
  thesis.n_bandpass = 3;
  thesis.lower_corner_floor = 0.5;
  QFilterParams binomial;
  binomial.kind = QFilterKind::binomial;
  binomial.order = 2;
  QFilterParams tf;
  tf.kind = QFilterKind::transfer_function;
  tf.numerator = {100.0};
  tf.denominator = {1.0, 20.0, 100.0};
  const double next = std::nextafter(1.0, 2.0);  // one ulp: the key must see it
  struct Variant {
    std::string name;
    QFilterParams base;
    std::function<void(QFilterParams&)> change;
  };
  const std::vector<Variant> variants = {
      {"cutoff", thesis, [&](QFilterParams& p) { p.cutoff *= next; }},
      {"fundamental", thesis, [&](QFilterParams& p) { p.fundamental *= next; }},
      {"n_bandpass", thesis, [](QFilterParams& p) { p.n_bandpass = 4; }},
      {"bandwidth", thesis, [&](QFilterParams& p) { p.bandwidth *= next; }},
      {"lower_corner_floor", thesis, [&](QFilterParams& p) { p.lower_corner_floor *= next; }},
      {"kind", thesis, [](QFilterParams& p) { p.kind = QFilterKind::notch; }},
      {"order", binomial, [](QFilterParams& p) { p.order = 3; }},
      {"numerator", tf, [](QFilterParams& p) { p.numerator = {0.0, 100.0}; }},  // same Q, other field
      {"numerator value", tf, [](QFilterParams& p) {
         p.numerator = {1.0, 100.0};
       }},
      {"denominator", tf, [](QFilterParams& p) { p.denominator = {1.0, 21.0, 100.0}; }},
  };
  for (const Variant& v : variants) {
    QFilterParams changed = v.base;
    v.change(changed);
    for (bool derivative : {false, true}) {
      const QFilter base(v.base, kDt, derivative);  // stored (or already there)
      const QFilterCacheStats before = QFilterDesignCache::stats();
      const QFilter other(changed, kDt, derivative);
      EXPECT_EQ(QFilterDesignCache::stats().misses, before.misses + 1) << v.name << " must be in the key";
      expect_identical(outputs(other), outputs(uncached(changed, kDt, derivative)), v.name);
    }
  }
  // dt and derivative.
  QFilterDesignCache::clear();
  const QFilter base(thesis, kDt);
  QFilterCacheStats before = QFilterDesignCache::stats();
  const QFilter other_dt(thesis, kDt * next);
  EXPECT_EQ(QFilterDesignCache::stats().misses, before.misses + 1) << "dt must be in the key";
  expect_identical(outputs(other_dt), outputs(uncached(thesis, kDt * next, false)), "dt");
  before = QFilterDesignCache::stats();
  const QFilter derivative(thesis, kDt, true);
  EXPECT_EQ(QFilterDesignCache::stats().misses, before.misses + 1) << "derivative must be in the key";
}

TEST(QFilterDesignCache, RetuningACopyLeavesThePrototypeAlone) {
  CacheScope scope;
  QFilterParams p;
  p.n_bandpass = 5;
  p.bandwidth = 30.0;
  p.lower_corner_floor = 1.0;
  for (bool derivative : {false, true}) {
    QFilter first(p, kDt, derivative);  // designed and stored
    QFilter second(p, kDt, derivative);  // copied from the prototype
    first.retune(17.0);
    second.retune(13.0);
    for (int n = 0; n < 100; ++n) {
      first.update(1.0);
      second.update(-1.0);
    }
    const QFilter third(p, kDt, derivative);
    EXPECT_EQ(third.params().fundamental, 15.0);
    expect_identical(outputs(third), outputs(uncached(p, kDt, derivative)), "after retuning copies");
  }
}

TEST(QFilterDesignCache, IsBoundedAndEvictsTheLeastRecentlyUsed) {
  CacheScope scope;
  QFilterParams p;  // classical DOB: one state per design
  const std::size_t n = QFilterDesignCache::kMaxEntries + 20;
  for (std::size_t i = 0; i < n; ++i) {
    p.cutoff = 1.0 + static_cast<double>(i);
    const QFilter f(p, kDt);
  }
  QFilterCacheStats s = QFilterDesignCache::stats();
  EXPECT_EQ(s.entries, QFilterDesignCache::kMaxEntries);
  EXPECT_EQ(s.states, QFilterDesignCache::kMaxEntries);
  // The first 20 were evicted (misses again), the newest is still there (a hit).
  p.cutoff = static_cast<double>(n);
  { const QFilter newest(p, kDt); }
  EXPECT_EQ(QFilterDesignCache::stats().hits, s.hits + 1);
  p.cutoff = 1.0;
  { const QFilter oldest(p, kDt); }
  EXPECT_EQ(QFilterDesignCache::stats().misses, s.misses + 1);

  // The state bound: thesis banks of 2001 states each, at most kMaxStates in all.
  QFilterDesignCache::clear();
  QFilterParams big;
  big.n_bandpass = 1000;
  big.fundamental = 15.0;
  const std::size_t fit = QFilterDesignCache::kMaxStates / 2001;
  for (std::size_t i = 0; i < fit + 3; ++i) {
    big.cutoff = 5.5 + static_cast<double>(i);  // never a corner 15 i +- 10: no merging
    const QFilter f(big, 1e-4);
    ASSERT_EQ(f.order(), 2001);
  }
  s = QFilterDesignCache::stats();
  EXPECT_EQ(s.entries, fit);
  EXPECT_LE(s.states, QFilterDesignCache::kMaxStates);
}

TEST(QFilterDesignCache, DisabledDesignsAfreshAndStoresNothing) {
  CacheScope scope;
  QFilterParams p;
  p.n_bandpass = 2;
  { const QFilter f(p, kDt); }
  EXPECT_EQ(QFilterDesignCache::stats().entries, 1u);
  QFilterDesignCache::set_enabled(false);
  EXPECT_FALSE(QFilterDesignCache::enabled());
  const QFilterCacheStats before = QFilterDesignCache::stats();
  p.n_bandpass = 3;
  { const QFilter f(p, kDt); }
  p.n_bandpass = 2;
  { const QFilter f(p, kDt); }
  const QFilterCacheStats after = QFilterDesignCache::stats();
  EXPECT_EQ(after.entries, before.entries);
  EXPECT_EQ(after.hits, before.hits);
  EXPECT_EQ(after.misses, before.misses);
  QFilterDesignCache::set_enabled(true);
  QFilterDesignCache::clear();
  const QFilterCacheStats cleared = QFilterDesignCache::stats();
  EXPECT_EQ(cleared.entries, 0u);
  EXPECT_EQ(cleared.states, 0u);
  EXPECT_EQ(cleared.hits + cleared.misses, 0u);
}

TEST(QFilterDesignCache, ConcurrentConstructionGivesTheSameFilters) {
  CacheScope scope;
  const std::vector<QFilterParams> ds = designs();
  std::vector<std::vector<double>> expected;
  for (const QFilterParams& p : ds) {
    for (bool derivative : {false, true}) expected.push_back(outputs(uncached(p, kDt, derivative)));
  }
  std::atomic<int> mismatches{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int round = 0; round < 60; ++round) {
        const std::size_t k = static_cast<std::size_t>(round * 7 + t * 3) % expected.size();
        // Concurrent eviction; the last at round 30, so thread 0's own later rounds
        // (its keys repeat every 10 rounds) must hit.
        if (t == 0 && round % 10 == 0 && round <= 30) QFilterDesignCache::clear();
        const QFilter f(ds[k / 2], kDt, k % 2 == 1);
        const std::vector<double> y = outputs(f);
        if (std::memcmp(y.data(), expected[k].data(), y.size() * sizeof(double)) != 0) ++mismatches;
      }
    });
  }
  for (std::thread& th : threads) th.join();
  EXPECT_EQ(mismatches.load(), 0);
  EXPECT_GT(QFilterDesignCache::stats().hits, 0u);
}

}  // namespace
}  // namespace quadrobust
