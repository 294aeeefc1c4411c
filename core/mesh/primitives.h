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

namespace shape {

// Closed capsule along +z: a cylinder of the given radius and length (of the straight part)
// with hemispherical caps; nu segments around, nv rings along the whole shape (>= 4).
Mesh capsule(double radius, double length, int nu, int nv);

// A near-isometric articulation: vertices with z above `joint_z` rotate about the x axis
// through (0, 0, joint_z) by `angle` radians, blended smoothly over `width` so the surface
// bends instead of tearing. Used to pose synthetic shapes.
Mesh bendMesh(const Mesh& mesh, double joint_z, double angle, double width);

}  // namespace shape

namespace shape {

// A capsule (radius 0.2, straight part 2 long, along +z from z = 0) with three bumps of
// different sizes at places that no rotation or reflection relates, so the shape has no
// symmetry, intrinsic or extrinsic: for correspondence tests and benchmarks. nu by nv as in
// capsule() (nu = 100, nv = 251 gives 25,002 vertices).
Mesh lumpyCapsule(int nu, int nv);

}  // namespace shape
