#include "detectors/tod/learning_board.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "models/procedural.h"

namespace testbed::tod_learning {

Eigen::Vector3d ChessPattern::Corner(int a, int b) const {
  return {origin.x() + (a + 1) * square_m, origin.y() + (b + 1) * square_m, 0.0};
}

std::vector<cv::Point3f> ChessPattern::CornersInBoard() const {
  std::vector<cv::Point3f> out;
  out.reserve(static_cast<std::size_t>(InnerX() * InnerY()));
  for (int b = 0; b < InnerY(); ++b) {
    for (int a = 0; a < InnerX(); ++a) {
      const Eigen::Vector3d p = Corner(a, b);
      out.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f);
    }
  }
  return out;
}

Eigen::Vector3d ChessPattern::SquareCentre(int i, int j) const {
  return {origin.x() + (i + 0.5) * square_m, origin.y() + (j + 0.5) * square_m, 0.0};
}

BoardGeometry DefaultBoard() {
  BoardGeometry g;
  ChessPattern& a = g.patterns[0];  // x < 0: 4 x 9 squares, 7.2 x 16.2 cm
  a.squares_x = 4;
  a.squares_y = 9;
  a.square_m = 0.018;
  a.origin = {-0.145 - 0.5 * a.squares_x * a.square_m, -0.5 * a.squares_y * a.square_m};
  ChessPattern& b = g.patterns[1];  // x > 0: 5 x 8 squares, 9.0 x 14.4 cm
  b.squares_x = 5;
  b.squares_y = 8;
  b.square_m = 0.018;
  b.origin = {0.145 - 0.5 * b.squares_x * b.square_m, -0.5 * b.squares_y * b.square_m};
  return g;
}

Model MakeBoardModel(const BoardGeometry& g, int id, const std::string& name) {
  const int W = static_cast<int>(std::lround(g.size_x * g.px_per_m));
  const int H = static_cast<int>(std::lround(g.size_y * g.px_per_m));
  auto tex = std::make_shared<Texture>();
  tex->width = W;
  tex->height = H;
  // Paper white with a slight grey, black ink not quite black (laser print).
  const std::uint8_t kWhite = 235, kBlack = 22;
  tex->rgb.assign(static_cast<std::size_t>(W) * H * 3, kWhite);
  // Texel (c, r) covers board x in [c, c + 1) / px_per_m - size_x / 2 and, row 0 at the
  // top of the image (v = 1), board y = size_y / 2 - r / px_per_m.
  for (int r = 0; r < H; ++r) {
    const double y = g.size_y / 2 - (r + 0.5) / g.px_per_m;
    for (int c = 0; c < W; ++c) {
      const double x = (c + 0.5) / g.px_per_m - g.size_x / 2;
      for (const ChessPattern& p : g.patterns) {
        const double fi = (x - p.origin.x()) / p.square_m, fj = (y - p.origin.y()) / p.square_m;
        if (fi < 0 || fj < 0 || fi >= p.squares_x || fj >= p.squares_y) continue;
        const int i = static_cast<int>(fi), j = static_cast<int>(fj);
        if ((i + j) % 2 == 0) {
          std::uint8_t* t = &tex->rgb[(static_cast<std::size_t>(r) * W + c) * 3];
          t[0] = t[1] = t[2] = kBlack;
        }
      }
    }
  }
  Mesh mesh;
  const float hx = static_cast<float>(g.size_x / 2), hy = static_cast<float>(g.size_y / 2);
  mesh.positions = {{-hx, -hy, 0}, {hx, -hy, 0}, {hx, hy, 0}, {-hx, hy, 0}};
  mesh.normals.assign(4, Eigen::Vector3f::UnitZ());
  mesh.uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  Material mat;
  mat.name = "board";
  mat.base_color = Eigen::Vector3f::Ones();
  mat.texture = tex;
  mesh.materials = {mat};
  Model m = BuiltinModel(id, name, "board", std::move(mesh));
  m.textured = true;
  m.info = ComputeModelInfo(m.mesh);
  return m;
}

Eigen::Isometry3d PlaceObjectOnBoard(const Model& model) {
  const Eigen::Vector3d c = model.info.min + 0.5 * model.info.size;
  Eigen::Isometry3d board_from_obj = Eigen::Isometry3d::Identity();
  if (model.info.size.x() > model.info.size.y()) {
    board_from_obj.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  }
  const Eigen::Vector3d rc = board_from_obj.linear() * c;
  board_from_obj.translation() = Eigen::Vector3d(-rc.x(), -rc.y(), -model.info.min.z());
  return board_from_obj;
}

}  // namespace testbed::tod_learning
