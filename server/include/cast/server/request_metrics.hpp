#pragma once
// Request counters for GET /metrics: counts by route and status, latency sum and count by
// route, rendered in the Prometheus text exposition format (version 0.0.4).

#include <chrono>
#include <map>
#include <mutex>
#include <string>
#include <utility>

namespace cast::server {

class RequestMetrics {
 public:
  /// `route` is the route pattern ("/v1/robots/{id}") or "unmatched"; `seconds` >= 0.
  void record(const std::string& method, const std::string& route, int status, double seconds);

  /// cast_http_requests_total{method,route,status}, cast_http_request_duration_seconds
  /// {_sum,_count}{method,route}, cast_uptime_seconds.
  std::string prometheusText(double uptime_s) const;

 private:
  struct Latency {
    double sum_s = 0.0;
    long long count = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, std::string>, std::map<int, long long>> counts_;
  std::map<std::pair<std::string, std::string>, Latency> latency_;
};

}  // namespace cast::server
