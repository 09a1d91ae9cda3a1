#include "inference/frechet_distance.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace glimpse {

double DiscreteFrechet(std::span<const Vec2> a, std::span<const Vec2> b) {
  if (a.empty() || b.empty()) throw std::invalid_argument("Frechet distance of an empty curve");
  // The max and min below drop NaN, which would make a NaN curve look identical.
  for (std::span<const Vec2> c : {a, b})
    for (const Vec2& p : c)
      if (!std::isfinite(p.x()) || !std::isfinite(p.y()))
        throw std::invalid_argument("Frechet distance of a curve with a non-finite point");
  const size_t m = b.size();
  std::vector<double> row(m);
  std::vector<double> bx(m), by(m);
  for (size_t j = 0; j < m; ++j) bx[j] = b[j].x(), by[j] = b[j].y();
  auto d2 = [&](size_t i, size_t j) {
    const double dx = a[i].x() - bx[j], dy = a[i].y() - by[j];
    return dx * dx + dy * dy;
  };
  row[0] = d2(0, 0);
  for (size_t j = 1; j < m; ++j) row[j] = std::max(row[j - 1], d2(0, j));
  for (size_t i = 1; i < a.size(); ++i) {
    double diagonal = row[0];  // value at (i-1, j-1) for the next j
    row[0] = std::max(row[0], d2(i, 0));
    for (size_t j = 1; j < m; ++j) {
      const double up = row[j];
      row[j] = std::max(std::min({diagonal, up, row[j - 1]}), d2(i, j));
      diagonal = up;
    }
  }
  return std::sqrt(row[m - 1]);
}

double NormalizedFrechet(std::span<const Vec2> a, std::span<const Vec2> b, const Vec2& start,
                         const Vec2& goal) {
  const double scale = (goal - start).norm();
  if (!(scale > 0.0)) throw std::invalid_argument("Frechet normalisation: start == goal");
  return 100.0 * DiscreteFrechet(a, b) / scale;
}

}  // namespace glimpse
