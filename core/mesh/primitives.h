// Analytic shapes made in code, for tests and benchmarks (no data files needed).
#pragma once

#include "mesh/mesh.h"

namespace shape {

// Unit-radius icosphere: the icosahedron with each face split into 4, `subdivisions` times,
// vertices projected to the sphere. 10 * 4^s + 2 vertices (s = 5: 10,242; s = 6: 40,962).
Mesh icosphere(int subdivisions);

// Torus of tube centre radius R and tube radius r, nu segments around the axis and nv around
// the tube: nu * nv vertices, 2 * nu * nv faces, closed, genus 1.
Mesh torus(double R, double r, int nu, int nv);

// Flat open grid on [0,1]^2 with nx by ny vertices (a surface with boundary).
Mesh grid(int nx, int ny);

}  // namespace shape
