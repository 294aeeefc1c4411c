#include "http_gateway.h"

#include <google/protobuf/util/json_util.h>
#include <httplib.h>

#include <atomic>
#include <cctype>
#include <charconv>
#include <limits>
#include <optional>

#include "http_assets.h"
#include "http_status.h"
#include "shape_retrieval.grpc.pb.h"
#include "util/error.h"

namespace shape {
namespace {

// A request the HTTP layer itself refuses (a parameter that is not a number, a malformed
// header), reported like a gRPC failure.
struct HttpRefusal {
  grpc::Status status;
};

// Every response goes out as it is, with its length: httplib would otherwise compress text
// with brotli at its slowest setting (seconds per megabyte, e.g. three.js), which loopback
// and LAN clients do not need. `data` must outlive the response (static or `keep`).
void sendBytes(httplib::Response& res, int http_status, const char* data, size_t size,
               const char* type, std::shared_ptr<const std::string> keep = nullptr) {
  res.status = http_status;
  if (size == 0) return res.set_content("", type);
  res.set_content_provider(size, type,
                           [data, keep](size_t offset, size_t length, httplib::DataSink& sink) {
                             return sink.write(data + offset, length);
                           });
}

void sendString(httplib::Response& res, int http_status, std::string body, const char* type) {
  auto keep = std::make_shared<const std::string>(std::move(body));
  sendBytes(res, http_status, keep->data(), keep->size(), type, keep);
}

void sendJson(httplib::Response& res, int http_status, std::string body) {
  sendString(res, http_status, std::move(body), "application/json");
}

void sendStatus(httplib::Response& res, const grpc::Status& status) {
  sendJson(res, httpStatusOf(status), errorJson(status));
  if (httpStatusOf(status) == 429) res.set_header("Retry-After", "1");
}

void sendMessage(httplib::Response& res, const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  options.preserve_proto_field_names = true;
  std::string json;
  const auto s = google::protobuf::util::MessageToJsonString(message, &json, options);
  if (!s.ok())
    return sendStatus(res, grpc::Status(grpc::StatusCode::INTERNAL,
                                        "the reply cannot be written as JSON: " + s.ToString()));
  sendJson(res, 200, std::move(json));
}

template <class T>
T parseInteger(const std::string& text, const char* name) {
  T value{};
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end)
    throw HttpRefusal{grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                                   std::string(name) + " must be an integer of at most " +
                                       std::to_string(std::numeric_limits<T>::digits10) +
                                       " digits, not '" + text.substr(0, 64) + "'")};
  return value;
}

// A query parameter as an integer, or `fallback` when absent.
template <class T>
T intParam(const httplib::Request& req, const char* name, T fallback) {
  if (!req.has_param(name)) return fallback;
  return parseInteger<T>(req.get_param_value(name), name);
}

bool boolParam(const httplib::Request& req, const char* name) {
  if (!req.has_param(name)) return false;
  const std::string v = req.get_param_value(name);
  if (v == "1" || v == "true") return true;
  if (v.empty() || v == "0" || v == "false") return false;
  throw HttpRefusal{grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                                 std::string(name) + " must be true or false")};
}

// A header value reduced to what is safe in a response header.
std::string headerSafe(const std::string& s) {
  std::string out;
  for (char c : s)
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_') out += c;
  return out.substr(0, 128);
}

// The page shown instead of the app when the build had no three.js (npm ci not run).
std::string incompletePage() {
  std::string list;
  for (const std::string& f : missingWebAssets()) list += "<li><code>" + f + "</code></li>";
  return "<!doctype html><meta charset=utf-8><title>shape-server</title>"
         "<body style='font-family:sans-serif;max-width:40em;margin:3em auto'>"
         "<h1>The web page is not built into this shape-server</h1>"
         "<p>The build did not find these files of <code>web/</code>:</p><ul>" +
         list +
         "</ul><p>Install them with <code>npm ci --prefix web</code> (from the repository's "
         "lock file) and build again. The JSON API under <code>/api/</code> works without "
         "them.</p></body>";
}

}  // namespace

class HttpGateway::Impl {
 public:
  Impl(grpc::Server& server, const HttpOptions& options) : options_(options) {
    grpc::ChannelArguments args;
    // The server's own limits apply (the service's handlers, --max-message-mb); the
    // in-process client adds none of its own (its default would cap replies at 4 MiB).
    args.SetMaxReceiveMessageSize(-1);
    args.SetMaxSendMessageSize(-1);
    stub_ = v1::ShapeRetrieval::NewStub(server.InProcessChannel(args));
    if (!options.tls_cert.empty())
      http_ =
          std::make_unique<httplib::SSLServer>(options.tls_cert.c_str(), options.tls_key.c_str());
    else
      http_ = std::make_unique<httplib::Server>();
    if (!http_->is_valid())
      throw Error(ErrorCode::kUnavailable, "--http: cannot set up TLS with --tls-cert " +
                                               options.tls_cert + " and --tls-key " +
                                               options.tls_key);
    const int threads = std::max(4, options.threads);
    http_->new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
    http_->set_payload_max_length(static_cast<size_t>(options.max_body_bytes));
    http_->set_read_timeout(30);
    http_->set_write_timeout(30);
    http_->set_default_headers({{"X-Content-Type-Options", "nosniff"},
                                {"Referrer-Policy", "no-referrer"},
                                {"Cache-Control", "no-cache"}});
    routes();
  }

  // Binds; the port.
  int bind() {
    const std::string& a = options_.address;
    const size_t colon = a.rfind(':');
    if (colon == std::string::npos)
      throw Error(ErrorCode::kInvalidArgument, "--http " + a + ": expected host:port");
    std::string host = a.substr(0, colon);
    if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
      host = host.substr(1, host.size() - 2);
    int port = 0;
    try {
      port = parseInteger<int>(a.substr(colon + 1), "--http port");
    } catch (const HttpRefusal& r) {
      throw Error(ErrorCode::kInvalidArgument, r.status.error_message());
    }
    if (port < 0 || port > 65535)
      throw Error(ErrorCode::kInvalidArgument, "--http " + a + ": port out of range");
    if (port == 0) {
      port = http_->bind_to_any_port(host);
      if (port < 0) port = 0;
    } else if (!http_->bind_to_port(host, port)) {
      port = 0;
    }
    if (port == 0)
      throw Error(ErrorCode::kUnavailable,
                  "--http: cannot listen on " + a + " (address in use or invalid)");
    return port;
  }
  void serve() {
    http_->listen_after_bind();
    done_ = true;
  }
  // httplib's stop() does nothing before its loop runs: wait for it to start (or end).
  void stop() {
    for (int i = 0; i < 5000 && !http_->is_running() && !done_; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    http_->stop();
  }

 private:
  using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;

  // A handler whose refusals and exceptions become JSON errors (none escapes to httplib).
  static Handler guarded(Handler body) {
    return [body = std::move(body)](const httplib::Request& req, httplib::Response& res) {
      try {
        body(req, res);
      } catch (const HttpRefusal& r) {
        sendStatus(res, r.status);
      } catch (const std::bad_alloc&) {
        sendStatus(res, grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                                     "the server ran out of memory for this request"));
      } catch (const std::exception& e) {
        sendStatus(res, grpc::Status(grpc::StatusCode::INTERNAL,
                                     std::string("internal error: ") + e.what()));
      }
    };
  }

  // A client context carrying the request's Authorization header as the call's metadata.
  std::unique_ptr<grpc::ClientContext> context(const httplib::Request& req) const {
    auto c = std::make_unique<grpc::ClientContext>();
    c->set_deadline(std::chrono::system_clock::now() + options_.max_call +
                    std::chrono::seconds(60));
    if (req.has_header("Authorization")) {
      const std::string auth = req.get_header_value("Authorization");
      for (char ch : auth)
        if (static_cast<unsigned char>(ch) < 0x20 || static_cast<unsigned char>(ch) > 0x7e)
          throw HttpRefusal{grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                                         "the Authorization header must be printable ASCII "
                                         "('Bearer <token>')")};
      c->AddMetadata("authorization", auth);
    }
    return c;
  }

  template <class Reply>
  void finish(httplib::Response& res, const grpc::Status& status, const Reply& reply) {
    if (!status.ok()) return sendStatus(res, status);
    sendMessage(res, reply);
  }

  static int64_t pathId(const httplib::Request& req) {
    return parseInteger<int64_t>(req.matches[1].str(), "id");
  }

  void routes() {
    httplib::Server& s = *http_;
    s.Get("/api/stats", guarded([this](const httplib::Request& req, httplib::Response& res) {
            v1::StatsReply reply;
            auto c = context(req);
            finish(res, stub_->Stats(c.get(), v1::StatsRequest(), &reply), reply);
          }));
    s.Get("/api/shapes", guarded([this](const httplib::Request& req, httplib::Response& res) {
            v1::ListRequest request;
            request.set_after_id(intParam<int64_t>(req, "after", 0));
            request.set_page_size(intParam<int32_t>(req, "limit", 0));
            request.set_label(req.get_param_value("label"));
            v1::ListReply reply;
            auto c = context(req);
            finish(res, stub_->List(c.get(), request, &reply), reply);
          }));
    s.Get(R"(/api/shapes/(\d+))",
          guarded([this](const httplib::Request& req, httplib::Response& res) {
            v1::GetRequest request;
            request.set_id(pathId(req));
            v1::ShapeInfo reply;
            auto c = context(req);
            finish(res, stub_->Get(c.get(), request, &reply), reply);
          }));
    s.Get(R"(/api/shapes/(\d+)/mesh)",
          guarded([this](const httplib::Request& req, httplib::Response& res) {
            v1::GetRequest request;
            request.set_id(pathId(req));
            request.set_include_mesh(true);
            v1::ShapeInfo reply;
            auto c = context(req);
            const grpc::Status status = stub_->Get(c.get(), request, &reply);
            if (!status.ok()) return sendStatus(res, status);
            res.set_header("X-Shape-Format", headerSafe(reply.format()));
            res.set_header("Content-Disposition", "inline; filename=\"shape-" +
                                                      std::to_string(reply.id()) + "." +
                                                      headerSafe(reply.format()) + "\"");
            sendString(res, 200, std::move(*reply.mutable_mesh()), "application/octet-stream");
          }));
    s.Delete(R"(/api/shapes/(\d+))",
             guarded([this](const httplib::Request& req, httplib::Response& res) {
               v1::DeleteRequest request;
               request.set_id(pathId(req));
               v1::DeleteReply reply;
               auto c = context(req);
               finish(res, stub_->Delete(c.get(), request, &reply), reply);
             }));
    s.Post("/api/shapes", guarded([this](const httplib::Request& req, httplib::Response& res) {
             v1::IngestReply reply;
             auto c = context(req);
             auto writer = stub_->Ingest(c.get(), &reply);
             constexpr size_t kChunk = 256 << 10;  // well under the smallest --max-message-mb
             v1::IngestChunk chunk;
             v1::ShapeHeader* header = chunk.mutable_header();
             header->set_name(req.get_param_value("name"));
             header->set_label(req.get_param_value("label"));
             header->set_format(req.get_param_value("format"));
             size_t at = 0;
             do {
               chunk.set_data(req.body.substr(at, kChunk));
               at += kChunk;
               if (!writer->Write(chunk)) break;  // the call has ended: Finish() says why
               chunk.clear_header();
             } while (at < req.body.size());
             writer->WritesDone();
             finish(res, writer->Finish(), reply);
           }));
    s.Get("/api/query", guarded([this](const httplib::Request& req, httplib::Response& res) {
            v1::QueryRequest request;
            if (!req.has_param("id"))
              throw HttpRefusal{
                  grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                               "GET /api/query needs id=ID; POST the mesh file to query by mesh")};
            request.set_id(intParam<int64_t>(req, "id", 0));
            request.set_top_k(intParam<int32_t>(req, "k", 0));
            request.set_exact(boolParam(req, "exact"));
            v1::QueryReply reply;
            auto c = context(req);
            finish(res, stub_->Query(c.get(), request, &reply), reply);
          }));
    s.Post("/api/query", guarded([this](const httplib::Request& req, httplib::Response& res) {
             v1::QueryRequest request;
             request.set_mesh(req.body);
             request.set_format(req.get_param_value("format"));
             request.set_top_k(intParam<int32_t>(req, "k", 0));
             request.set_exact(boolParam(req, "exact"));
             request.set_as_sent(boolParam(req, "as_sent"));
             v1::QueryReply reply;
             auto c = context(req);
             finish(res, stub_->Query(c.get(), request, &reply), reply);
           }));
    s.Post("/api/train", guarded([this](const httplib::Request& req, httplib::Response& res) {
             v1::TrainRequest request;
             if (!req.body.empty()) {
               const auto parsed = google::protobuf::util::JsonStringToMessage(req.body, &request);
               if (!parsed.ok())
                 throw HttpRefusal{
                     grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                                  "the body must be a TrainRequest in JSON: " + parsed.ToString())};
             }
             v1::TrainReply reply;
             auto c = context(req);
             finish(res, stub_->TrainVocabulary(c.get(), request, &reply), reply);
           }));
    s.Post("/api/evaluate", guarded([this](const httplib::Request& req, httplib::Response& res) {
             v1::EvaluateReply reply;
             auto c = context(req);
             finish(res, stub_->Evaluate(c.get(), v1::EvaluateRequest(), &reply), reply);
           }));
    auto page = [](const httplib::Request& req, httplib::Response& res) {
      std::string path = req.path;
      if (path.rfind("/api/", 0) == 0 || path == "/api")
        return sendStatus(res, grpc::Status(grpc::StatusCode::NOT_FOUND,
                                            "no route " + req.method + " " + path.substr(0, 256) +
                                                " (see server/http_gateway.h)"));
      if (path == "/") path = "/index.html";
      if (path == "/index.html" && !missingWebAssets().empty())
        return sendString(res, 200, incompletePage(), "text/html; charset=utf-8");
      if (const WebAsset* a = findWebAsset(path))
        return sendBytes(res, 200, a->data, a->size, a->content_type);
      sendString(res, 404,
                 missingWebAssets().empty()
                     ? "not found\n"
                     : "not found (this build lacks web/node_modules: npm ci --prefix web, "
                       "then build again)\n",
                 "text/plain; charset=utf-8");
    };
    s.Get(R"(/.*)", page);
    s.Post(R"(/.*)", page);
    s.Delete(R"(/.*)", page);
    s.Put(R"(/.*)", page);
    s.set_error_handler([](const httplib::Request&, httplib::Response& res) {
      if (res.has_header("Content-Type")) return;  // a handler's own error
      grpc::StatusCode code = grpc::StatusCode::UNKNOWN;
      std::string message = "HTTP " + std::to_string(res.status);
      if (res.status == 413) {
        code = grpc::StatusCode::RESOURCE_EXHAUSTED;
        message =
            "the request body is larger than this server takes (--max-message-mb, "
            "--max-mesh-mb)";
      } else if (res.status == 400) {
        code = grpc::StatusCode::INVALID_ARGUMENT;
        message = "malformed HTTP request";
      } else if (res.status == 404) {
        code = grpc::StatusCode::NOT_FOUND;
        message = "not found";
      }
      sendJson(res, res.status, errorJson(grpc::Status(code, message)));
    });
    s.set_exception_handler(
        [](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
          sendStatus(res, grpc::Status(grpc::StatusCode::INTERNAL, "internal error"));
        });
  }

  HttpOptions options_;
  std::unique_ptr<v1::ShapeRetrieval::Stub> stub_;
  std::unique_ptr<httplib::Server> http_;
  std::atomic<bool> done_{false};
};

HttpGateway::HttpGateway(grpc::Server& server, const HttpOptions& options)
    : impl_(std::make_unique<Impl>(server, options)), tls_(!options.tls_cert.empty()) {
  port_ = impl_->bind();
  thread_ = std::thread([this] { impl_->serve(); });
}

HttpGateway::~HttpGateway() {
  stop();
  if (thread_.joinable()) thread_.join();
}

void HttpGateway::stop() { impl_->stop(); }

}  // namespace shape
