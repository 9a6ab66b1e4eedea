// The server's flags: docs/API.md shows the table the parser reads, every flag's bounds are
// enforced with a message naming the flag and the value, and --max-plan-s mirrors the plan
// option time_limit_s's bound.

#include "cast/api/plan_options.hpp"
#include "cast/server/server_options.hpp"
#include "support/doc_block.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace {

using cast::server::parseServerOptions;
using cast::server::ServerOptions;
using cast::server::ServerUsageError;

ServerOptions parse(std::vector<std::string> args) {
  return parseServerOptions(args, std::nullopt);
}

std::string usageError(std::vector<std::string> args) {
  try {
    parse(std::move(args));
  } catch (const ServerUsageError& e) {
    return e.what();
  }
  return "no error";
}

TEST(ServerOptions, TheDocShowsTheFlagsTable) {
  const std::optional<std::string> doc =
      cast::testing::docBlock(std::string(CAST_SOURCE_DIR) + "/docs/API.md", "server-flags");
  ASSERT_TRUE(doc.has_value()) << "docs/API.md has no server-flags markers";
  EXPECT_EQ(*doc, cast::server::serverFlagsMarkdown())
      << "docs/API.md's flags differ from server/src/server_options.cpp; paste between the "
         "markers:\n"
      << cast::server::serverFlagsMarkdown();
}

TEST(ServerOptions, FlagsAreReadAndTheirDefaultsKept) {
  const ServerOptions defaults = parse({});
  EXPECT_EQ(defaults.port, 8080);
  EXPECT_EQ(defaults.max_body_bytes, std::size_t{64} << 20);
  EXPECT_EQ(defaults.max_plan_time_s, 120.0);
  const ServerOptions o =
      parse({"--port", "0", "--max-body-mb", "2", "--max-plan-s", "3600", "--workers", "3",
             "--data-dir", "/tmp/x", "--token", "", "--import-s", "5", "--max-cache-mb", "0"});
  EXPECT_EQ(o.port, 0);
  EXPECT_EQ(o.max_body_bytes, std::size_t{2} << 20);
  EXPECT_EQ(o.max_plan_time_s, 3600.0);
  EXPECT_EQ(o.workers, 3);
  EXPECT_EQ(o.data_dir, "/tmp/x");
  EXPECT_EQ(o.import_s, 5);
  EXPECT_EQ(o.max_cache_mb, 0u);
  EXPECT_EQ(o.store, "");  // sqlite:<data dir>/cast.db
  EXPECT_EQ(parse({"--store", "sqlite:/var/cast/one.db"}).store, "sqlite:/var/cast/one.db");
  EXPECT_EQ(parse({"--store", "postgresql://cast@db/cast"}).store, "postgresql://cast@db/cast");
  EXPECT_EQ(parse({"--store", "postgres:///cast?host=/run/pg"}).store,
            "postgres:///cast?host=/run/pg");
  EXPECT_EQ(parseServerOptions({}, std::string("secret")).token, "secret");
}

TEST(ServerOptions, ErrorsNameTheFlagAndTheValue) {
  EXPECT_EQ(usageError({"--port", "70000"}),
            "--port: expected an integer in 0..65535, got '70000'");
  EXPECT_EQ(usageError({"--max-plan-s", "0"}),
            "--max-plan-s: expected an integer in 1..3600, got '0'");
  EXPECT_EQ(usageError({"--workers", "two"}),
            "--workers: expected an integer in 0..256, got 'two'");
  EXPECT_EQ(usageError({"--host", ""}), "--host: empty");
  EXPECT_EQ(usageError({"--store", "mysql://db"}),
            "--store: expected sqlite:PATH or postgresql://..., got 'mysql://db'");
  EXPECT_EQ(usageError({"--store", "sqlite:"}),
            "--store: expected sqlite:PATH or postgresql://..., got 'sqlite:'");
  EXPECT_EQ(usageError({"--port"}), "--port: missing value");
  EXPECT_EQ(usageError({"--host", "10.0.0.1"}),
            "refusing to listen on non-loopback host '10.0.0.1' without a token: pass --token T "
            "or set CAST_TOKEN");
  const std::string unknown = usageError({"--colour", "red"});
  EXPECT_EQ(
      unknown.rfind("unknown argument '--colour' (usage: cast-server [--host H] [--port P]", 0), 0u)
      << unknown;
  EXPECT_NE(unknown.find("[--max-event-streams N])"), std::string::npos) << unknown;
}

// The server caps options.time_limit_s with --max-plan-s: the flag takes what the option takes.
TEST(ServerOptions, MaxPlanSecondsMirrorsTheTimeLimitOption) {
  const double upper = cast::api::findPlanOption("time_limit_s")->upper;
  EXPECT_EQ(parse({"--max-plan-s", std::to_string(static_cast<long long>(upper))}).max_plan_time_s,
            upper);
  EXPECT_NE(usageError({"--max-plan-s", std::to_string(static_cast<long long>(upper) + 1)})
                .find("expected an integer in 1.." + std::to_string(static_cast<long long>(upper))),
            std::string::npos);
}

}  // namespace
