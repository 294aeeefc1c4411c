#include "records_commands.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "connection.h"
#include "mesh/read_mesh.h"
#include "util/error.h"

namespace shape {

int runQuery(Connection& server, const QueryArgs& a, std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Connection::Stub& stub = server.stub();
    v1::QueryRequest req;
    if (!a.mesh.empty()) {
      req.set_mesh(readFile(a.mesh));
      req.set_format(formatFromPath(a.mesh));
    } else {
      req.set_id(a.id);
    }
    req.set_top_k(a.top_k);
    req.set_exact(a.exact);
    req.set_as_sent(a.as_sent);
    v1::QueryReply reply;
    auto ctx = server.context();
    const grpc::Status s = stub.Query(ctx.get(), req, &reply);
    if (!s.ok()) return fail(err, s, "query");
    if (a.json) {
      nlohmann::json j = {{"matches", nlohmann::json::array()},
                          {"vocabulary_id", reply.vocabulary_id()},
                          {"candidates", reply.candidates()},
                          {"seconds", reply.seconds()}};
      if (!a.mesh.empty()) {
        j["query_faces"] = reply.query_faces();
        j["query_simplified_from"] = reply.query_simplified_from();
      }
      for (const auto& m : reply.matches())
        j["matches"].push_back({{"id", m.id()},
                                {"name", m.name()},
                                {"label", m.label()},
                                {"distance", m.distance()},
                                {"level_distances", std::vector<double>(m.level_distances().begin(),
                                                                        m.level_distances().end())},
                                {"spectrum_distance", m.spectrum_distance()}});
      out << j.dump(2) << "\n";
      return 0;
    }
    out << std::left << std::setw(6) << "rank" << std::setw(8) << "id" << std::setw(24) << "name"
        << std::setw(16) << "label" << std::right << std::setw(12) << "distance"
        << "  levels | spectrum\n";
    int rank = 1;
    for (const auto& m : reply.matches()) {
      out << std::left << std::setw(6) << rank++ << std::setw(8) << m.id() << std::setw(24)
          << m.name() << std::setw(16) << m.label() << std::right << std::fixed
          << std::setprecision(6) << std::setw(12) << m.distance() << " ";
      for (double d : m.level_distances()) out << " " << std::setprecision(4) << d;
      if (m.spectrum_distance() > 0) out << " | " << std::setprecision(4) << m.spectrum_distance();
      out << "\n";
    }
    out << reply.matches_size() << " matches, " << reply.candidates() << " scored exactly, "
        << std::setprecision(1) << reply.seconds() * 1000 << " ms (vocabulary "
        << reply.vocabulary_id() << ")\n";
    if (reply.query_simplified_from() > 0)
      out << "the mesh's " << reply.query_simplified_from() << " faces were simplified to "
          << reply.query_faces()
          << ", the collection's median, to compare it at the collection's resolution "
             "(--as-sent: as it is)\n";
    return 0;
  });
}

int runGet(Connection& server, int64_t id, const std::string& mesh_out, bool json,
           std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Connection::Stub& stub = server.stub();
    v1::GetRequest req;
    req.set_id(id);
    req.set_include_mesh(!mesh_out.empty());
    v1::ShapeInfo info;
    auto ctx = server.context();
    const grpc::Status s = stub.Get(ctx.get(), req, &info);
    if (!s.ok()) return fail(err, s, "get");
    if (!mesh_out.empty()) {
      std::ofstream f(mesh_out, std::ios::binary);
      f << info.mesh();
      if (!f) throw Error(ErrorCode::kIo, "cannot write '" + mesh_out + "'");
    }
    if (json) {
      out << infoJson(info).dump(2) << "\n";
    } else {
      out << "id " << info.id() << "  " << info.name() << "  label '" << info.label() << "'\n"
          << info.vertices() << " vertices, " << info.faces() << " faces, "
          << info.repairs().components() << " component(s), " << info.format() << ", "
          << info.mesh_bytes() << " bytes, hash " << info.content_hash() << "\n"
          << info.eigenpairs() << " eigenpairs (max residual " << info.max_residual() << "), "
          << (info.has_histogram() ? "histogram under the active vocabulary" : "no histogram")
          << ", stored " << info.created_at() << "\n";
      for (const auto& [k, v] : info.metadata()) out << "  " << k << " = " << v << "\n";
    }
    return 0;
  });
}

int runList(Connection& server, int64_t after_id, int limit, const std::string& label, bool json,
            std::ostream& out, std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Connection::Stub& stub = server.stub();
    nlohmann::json j = nlohmann::json::array();
    int64_t total = 0;
    int shown = 0;
    for (int64_t after = after_id;;) {
      v1::ListRequest req;
      req.set_after_id(after);
      req.set_page_size(std::min(1000, limit - shown));
      req.set_label(label);
      v1::ListReply reply;
      auto ctx = server.context();
      const grpc::Status s = stub.List(ctx.get(), req, &reply);
      if (!s.ok()) return fail(err, s, "list");
      total = reply.total();
      for (const auto& info : reply.shapes()) {
        if (json)
          j.push_back(infoJson(info));
        else
          out << std::left << std::setw(8) << info.id() << std::setw(28) << info.name()
              << std::setw(16) << info.label() << std::right << std::setw(8) << info.vertices()
              << " vertices\n";
        ++shown;
      }
      after = reply.next_after_id();
      if (after == 0 || shown >= limit) break;
    }
    if (json)
      out << nlohmann::json{{"shapes", j}, {"total", total}}.dump(2) << "\n";
    else
      out << shown << " of " << total << " shapes\n";
    return 0;
  });
}

int runDelete(Connection& server, const std::vector<int64_t>& ids, std::ostream& out,
              std::ostream& err) {
  return guardCommand(err, [&]() -> int {
    Connection::Stub& stub = server.stub();
    int failed = 0;
    for (int64_t id : ids) {
      v1::DeleteRequest req;
      req.set_id(id);
      v1::DeleteReply reply;
      auto ctx = server.context(1);
      const grpc::Status s = stub.Delete(ctx.get(), req, &reply);
      if (!s.ok()) {
        fail(err, s, "delete " + std::to_string(id));
        ++failed;
      } else {
        out << "deleted " << id << "\n";
      }
    }
    return failed ? 1 : 0;
  });
}

ClientCommand addQueryCommand(CLI::App& app) {
  auto a = std::make_shared<QueryArgs>();
  CLI::App* c = app.add_subcommand("query", "Rank stored shapes against a mesh or a stored id");
  c->add_option("MESH", a->mesh, "Mesh file to query with (not stored)");
  c->add_option("--id", a->id, "Query with a stored shape instead");
  c->add_option("-k,--top", a->top_k, "Number of matches")
      ->default_val(a->top_k)
      ->check(CLI::Range(1, 10000));
  c->add_flag("--exact", a->exact, "Rank every stored shape (skip the index)");
  c->add_flag("--as-sent", a->as_sent,
              "Compare MESH as it is; by default a mesh with over twice the faces of nine in "
              "ten stored shapes is first simplified to their median face count");
  c->add_flag("--json", a->json, "Print one JSON object");
  return {c, [a](Connection& server) {
            if (a->mesh.empty() == (a->id == 0)) {
              std::cerr << "error: query takes a MESH file or --id ID (one of them)\n";
              return 2;
            }
            return runQuery(server, *a, std::cout, std::cerr);
          }};
}

ClientCommand addGetCommand(CLI::App& app) {
  struct Args {
    int64_t id = 0;
    std::string mesh;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand("get", "Show one stored shape");
  c->add_option("ID", a->id, "Shape id")->required();
  c->add_option("--mesh-out", a->mesh, "Write the stored mesh file here");
  c->add_flag("--json", a->json, "Print one JSON object");
  return {c, [a](Connection& server) {
            return runGet(server, a->id, a->mesh, a->json, std::cout, std::cerr);
          }};
}

ClientCommand addListCommand(CLI::App& app) {
  struct Args {
    int64_t after = 0;
    int limit = 100;
    std::string label;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand("list", "List stored shapes by id");
  c->add_option("--after", a->after, "Start after this id")->default_val(0);
  c->add_option("--limit", a->limit, "Most shapes to show")
      ->default_val(a->limit)
      ->check(CLI::Range(1, 100000000));
  c->add_option("--label", a->label, "Only shapes with this label");
  c->add_flag("--json", a->json, "Print one JSON object");
  return {c, [a](Connection& server) {
            return runList(server, a->after, a->limit, a->label, a->json, std::cout, std::cerr);
          }};
}

ClientCommand addDeleteCommand(CLI::App& app) {
  auto ids = std::make_shared<std::vector<int64_t>>();
  CLI::App* c = app.add_subcommand("delete", "Remove stored shapes");
  c->add_option("ID", *ids, "Shape ids")->required();
  return {c, [ids](Connection& server) { return runDelete(server, *ids, std::cout, std::cerr); }};
}

}  // namespace shape
