// shape-client: thin main. Sets up the connection flags, lets each command add its own
// subcommand and flags, opens the channel to shape-server when a command first calls it, and
// runs the command that was given.
#include <grpcpp/grpcpp.h>

#include <CLI/CLI.hpp>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <vector>

#include "connection.h"
#include "correspondence_commands.h"
#include "describe_command.h"
#include "evaluate_command.h"
#include "fsg_commands.h"
#include "ingest_command.h"
#include "records_commands.h"
#include "train_commands.h"
#include "util/allocator.h"
#include "util/error.h"

namespace {

std::unique_ptr<shape::v1::ShapeRetrieval::StubInterface> openChannel(
    const shape::ConnectionArgs& c) {
  std::shared_ptr<grpc::ChannelCredentials> creds = grpc::InsecureChannelCredentials();
  if (!c.tls_ca.empty()) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = shape::readFile(c.tls_ca);
    creds = grpc::SslCredentials(ssl);
  }
  grpc::ChannelArguments ch;
  ch.SetMaxReceiveMessageSize(256 << 20);
  ch.SetMaxSendMessageSize(256 << 20);
  return shape::v1::ShapeRetrieval::NewStub(grpc::CreateCustomChannel(c.server, creds, ch));
}

}  // namespace

int main(int argc, char** argv) {
  shape::tuneAllocatorForLargeMatrices();
  CLI::App app{"shape-client: non-rigid 3D shape retrieval (spectral graph wavelet signatures)"};
  app.require_subcommand(1);
  app.fallthrough();

  // Connection to shape-server (every command but describe and evaluate --local).
  shape::ConnectionArgs conn;
  std::string token_file;
  if (const char* env = std::getenv("SHAPE_SERVER")) conn.server = env;
  if (const char* env = std::getenv("SHAPE_TOKEN")) conn.token = env;
  app.add_option("--server", conn.server, "shape-server address host:port (env SHAPE_SERVER)")
      ->default_val(conn.server);
  app.add_option("--token", conn.token,
                 "The server's token, sent with every call (env SHAPE_TOKEN)");
  app.add_option("--token-file", token_file, "File holding the token");
  app.add_option("--tls-ca", conn.tls_ca, "PEM root certificates: connect with TLS");
  app.add_option("--timeout", conn.timeout, "Deadline of each call in seconds (train: 20x)")
      ->default_val(conn.timeout)
      ->check(CLI::Range(0.001, 86400.0));

  const std::vector<shape::ClientCommand> commands = {shape::addDescribeCommand(app),
                                                      shape::addEvaluateCommand(app),
                                                      shape::addIngestCommand(app),
                                                      shape::addQueryCommand(app),
                                                      shape::addGetCommand(app),
                                                      shape::addListCommand(app),
                                                      shape::addDeleteCommand(app),
                                                      shape::addTrainCommand(app),
                                                      shape::addStatsCommand(app),
                                                      shape::addRegisterCommand(app),
                                                      shape::addCorrespondCommand(app),
                                                      shape::addSegmentCommand(app),
                                                      shape::addCorrespondEvalCommand(app),
                                                      shape::addSegmentTransferCommand(app)};

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (!token_file.empty()) {
    std::ifstream f(token_file);
    if (!f) {
      std::cerr << "error: cannot read the token file '" << token_file << "'\n";
      return 2;
    }
    std::getline(f, conn.token);
    while (!conn.token.empty() && (conn.token.back() == '\r' || conn.token.back() == ' '))
      conn.token.pop_back();
  }
  shape::Connection server(conn, openChannel);
  try {
    for (const shape::ClientCommand& c : commands)
      if (c.app->parsed()) return c.run(server);
  } catch (const shape::Error& e) {
    std::cerr << "error (" << shape::errorCodeName(e.code()) << "): " << e.what() << "\n";
    return 1;
  }
  return 0;
}
