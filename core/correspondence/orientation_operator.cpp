#include "correspondence/orientation_operator.h"

#include <Eigen/Geometry>

namespace shape {

OrientationFrames orientationFrames(const Mesh& mesh, const Eigen::MatrixXd& phi) {
  const int nf = mesh.numFaces();
  OrientationFrames o;
  o.corner_sum.setZero(nf, phi.cols());
  o.hat_gradients.setZero(nf, 9);
  o.normals.setZero(nf, 3);
  for (int t = 0; t < nf; ++t) {
    const Eigen::Vector3d x0 = mesh.V.row(mesh.F(t, 0)).transpose(),
                          x1 = mesh.V.row(mesh.F(t, 1)).transpose(),
                          x2 = mesh.V.row(mesh.F(t, 2)).transpose();
    const Eigen::Vector3d c = (x1 - x0).cross(x2 - x0);
    const double twice_area = c.norm();
    if (!(twice_area > 0)) continue;
    const Eigen::Vector3d n = c / twice_area;
    o.normals.row(t) = n.transpose();
    // ∇B_i = n × (x_k - x_j) / (2 area) for the corners (i, j, k) in counter-clockwise order.
    const Eigen::Vector3d g0 = n.cross(x2 - x1) / twice_area, g1 = n.cross(x0 - x2) / twice_area,
                          g2 = n.cross(x1 - x0) / twice_area;
    o.hat_gradients.row(t) << g0.transpose(), g1.transpose(), g2.transpose();
    o.corner_sum.row(t) =
        (twice_area / 6) * (phi.row(mesh.F(t, 0)) + phi.row(mesh.F(t, 1)) + phi.row(mesh.F(t, 2)));
  }
  return o;
}

Eigen::MatrixXd orientationOperator(const Mesh& mesh, const OrientationFrames& o,
                                    const Eigen::MatrixXd& phi, const Eigen::VectorXd& f) {
  const int nf = mesh.numFaces();
  // Q_t = Σ_v <n_t × ∇f_t, ∇B_v,t> φ(v, :)
  Eigen::MatrixXd Q(nf, phi.cols());
  for (int t = 0; t < nf; ++t) {
    const Eigen::Vector3d g0 = o.hat_gradients.row(t).segment<3>(0).transpose(),
                          g1 = o.hat_gradients.row(t).segment<3>(3).transpose(),
                          g2 = o.hat_gradients.row(t).segment<3>(6).transpose();
    const int a = mesh.F(t, 0), b = mesh.F(t, 1), c = mesh.F(t, 2);
    const Eigen::Vector3d grad = f[a] * g0 + f[b] * g1 + f[c] * g2;
    const Eigen::Vector3d n = o.normals.row(t).transpose();
    const Eigen::Vector3d X = n.cross(grad);
    Q.row(t) = X.dot(g0) * phi.row(a) + X.dot(g1) * phi.row(b) + X.dot(g2) * phi.row(c);
  }
  return o.corner_sum.transpose() * Q;
}

}  // namespace shape
