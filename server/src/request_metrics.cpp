#include "cast/server/request_metrics.hpp"

#include <sstream>

namespace cast::server {

namespace {

// Label values are our own route patterns and method names; escape anyway (exposition format).
std::string escapeLabel(const std::string& value) {
  std::string out;
  for (const char c : value) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

}  // namespace

void RequestMetrics::record(const std::string& method, const std::string& route, int status,
                            double seconds) {
  const std::lock_guard lock(mutex_);
  const auto key = std::make_pair(method, route);
  ++counts_[key][status];
  Latency& latency = latency_[key];
  latency.sum_s += seconds;
  ++latency.count;
}

std::string RequestMetrics::prometheusText(double uptime_s) const {
  const std::lock_guard lock(mutex_);
  std::ostringstream out;
  out.precision(9);
  out << "# HELP cast_http_requests_total HTTP requests by method, route and status.\n"
      << "# TYPE cast_http_requests_total counter\n";
  for (const auto& [key, by_status] : counts_) {
    for (const auto& [status, count] : by_status) {
      out << "cast_http_requests_total{method=\"" << escapeLabel(key.first) << "\",route=\""
          << escapeLabel(key.second) << "\",status=\"" << status << "\"} " << count << "\n";
    }
  }
  out << "# HELP cast_http_request_duration_seconds Time from routing to response by route.\n"
      << "# TYPE cast_http_request_duration_seconds summary\n";
  for (const auto& [key, latency] : latency_) {
    const std::string labels =
        "{method=\"" + escapeLabel(key.first) + "\",route=\"" + escapeLabel(key.second) + "\"}";
    out << "cast_http_request_duration_seconds_sum" << labels << " " << latency.sum_s << "\n"
        << "cast_http_request_duration_seconds_count" << labels << " " << latency.count << "\n";
  }
  out << "# HELP cast_uptime_seconds Seconds since the server started.\n"
      << "# TYPE cast_uptime_seconds gauge\n"
      << "cast_uptime_seconds " << uptime_s << "\n";
  return out.str();
}

}  // namespace cast::server
