// A 3-vector of reals for use inside kernels (host and device), with the handful of operations the
// contact and integration kernels need, plus load/store from Views of shape (n, 3).
#pragma once

#include "base/kokkos_compat.hpp"
#include "base/types.hpp"

namespace barchan::kernels {

struct Vec3 {
  real x = 0, y = 0, z = 0;

  KOKKOS_FORCEINLINE_FUNCTION Vec3() = default;
  KOKKOS_FORCEINLINE_FUNCTION Vec3(real x_, real y_, real z_) : x(x_), y(y_), z(z_) {}

  KOKKOS_FORCEINLINE_FUNCTION real operator[](int k) const { return k == 0 ? x : (k == 1 ? y : z); }
  KOKKOS_FORCEINLINE_FUNCTION Vec3 operator+(const Vec3& o) const {
    return {x + o.x, y + o.y, z + o.z};
  }
  KOKKOS_FORCEINLINE_FUNCTION Vec3 operator-(const Vec3& o) const {
    return {x - o.x, y - o.y, z - o.z};
  }
  KOKKOS_FORCEINLINE_FUNCTION Vec3 operator-() const { return {-x, -y, -z}; }
  KOKKOS_FORCEINLINE_FUNCTION Vec3 operator*(real s) const { return {x * s, y * s, z * s}; }
  KOKKOS_FORCEINLINE_FUNCTION Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  KOKKOS_FORCEINLINE_FUNCTION Vec3& operator-=(const Vec3& o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
};

KOKKOS_FORCEINLINE_FUNCTION Vec3 operator*(real s, const Vec3& v) {
  return v * s;
}
KOKKOS_FORCEINLINE_FUNCTION real dot(const Vec3& a, const Vec3& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
KOKKOS_FORCEINLINE_FUNCTION Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
KOKKOS_FORCEINLINE_FUNCTION real norm(const Vec3& a) {
  return compat::math::sqrt(dot(a, a));
}

// Rows of (n, 3) Views as Vec3.
template <class View>
KOKKOS_FORCEINLINE_FUNCTION Vec3 load3(const View& v, int i) {
  return {v(i, 0), v(i, 1), v(i, 2)};
}
template <class View>
KOKKOS_FORCEINLINE_FUNCTION void store3(const View& v, int i, const Vec3& a) {
  v(i, 0) = a.x;
  v(i, 1) = a.y;
  v(i, 2) = a.z;
}
template <class View>
KOKKOS_FORCEINLINE_FUNCTION void atomic_add3(const View& v, int i, const Vec3& a) {
  Kokkos::atomic_add(&v(i, 0), a.x);
  Kokkos::atomic_add(&v(i, 1), a.y);
  Kokkos::atomic_add(&v(i, 2), a.z);
}

}  // namespace barchan::kernels
