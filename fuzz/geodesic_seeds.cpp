// seed_fuzz_geodesic FOLDER: writes closed and open meshes (a tetrahedron, an octahedron, a
// torus, two tetrahedra apart, a grid) as OFF into FOLDER, as fuzz_geodesic inputs (first
// byte: the format, OFF; second: the face budget's offset from 4), each with three budgets.
// scripts/fuzz.sh runs it before fuzzing.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace {

struct Off {
  std::vector<std::vector<double>> v;
  std::vector<std::vector<int>> f;
  std::string text() const {
    std::string s = "OFF\n" + std::to_string(v.size()) + " " + std::to_string(f.size()) + " 0\n";
    for (const auto& p : v)
      s += std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) + "\n";
    for (const auto& t : f)
      s += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " + std::to_string(t[2]) +
           "\n";
    return s;
  }
  void add(const Off& o, double shift) {
    const int base = static_cast<int>(v.size());
    for (auto p : o.v) {
      p[0] += shift;
      v.push_back(p);
    }
    for (const auto& t : o.f) f.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
};

Off tetrahedron() {
  return {{{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}},
          {{0, 1, 2}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}}};
}

Off octahedron() {
  return {{{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}},
          {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}}};
}

Off torus(int n, int m) {
  Off o;
  const double pi = std::acos(-1.0);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const double a = 2 * pi * i / n, b = 2 * pi * j / m;
      o.v.push_back({(1 + 0.3 * std::cos(b)) * std::cos(a), (1 + 0.3 * std::cos(b)) * std::sin(a),
                     0.3 * std::sin(b)});
    }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      const int a = i * m + j, b = ((i + 1) % n) * m + j, c = ((i + 1) % n) * m + (j + 1) % m,
                d = i * m + (j + 1) % m;
      o.f.push_back({a, b, c});
      o.f.push_back({a, c, d});
    }
  return o;
}

Off grid(int n) {
  Off o;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) o.v.push_back({1.0 * i, 1.0 * j, 0.1 * ((i * j) % 3)});
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j;
      o.f.push_back({a, a + n + 1, a + n + 2});
      o.f.push_back({a, a + n + 2, a + 1});
    }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: seed_fuzz_geodesic FOLDER\n";
    return 2;
  }
  const std::filesystem::path dir(argv[1]);
  std::filesystem::create_directories(dir);
  Off two = tetrahedron();
  two.add(tetrahedron(), 5);
  const std::vector<std::pair<std::string, Off>> meshes = {{"tetrahedron", tetrahedron()},
                                                           {"octahedron", octahedron()},
                                                           {"torus", torus(12, 8)},
                                                           {"two-tetrahedra", two},
                                                           {"grid", grid(6)}};
  int written = 0;
  for (const auto& [name, mesh] : meshes)
    for (const int budget : {0, 40, 255}) {
      std::ofstream o(dir / (name + "-" + std::to_string(budget)), std::ios::binary);
      o.put(static_cast<char>(1));  // OFF
      o.put(static_cast<char>(budget));
      o << mesh.text();
      ++written;
    }
  std::cout << "wrote " << written << " seeds to " << dir.string() << "\n";
  return 0;
}
