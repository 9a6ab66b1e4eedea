#pragma once
// A JSON answer too large to build at once (a trajectory of 100 000 samples is about 150 MB of
// text and several times that as a JSON tree): a frame (the small rest of the answer) and, at
// some places in it, arrays whose elements are made one at a time as the text is written, so that
// memory holds the frame and one piece of text, not the answer. The text is the frame's dump with
// each array in its place: the bytes a fully built value dumps to.

#include <nlohmann/json.hpp>

#include <cstddef>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace cast::api {

class StreamedJson {
 public:
  using Element = std::function<nlohmann::json(std::size_t)>;
  /// Takes one piece of text; false to stop writing (the client went away).
  using Sink = std::function<bool(std::string_view)>;

  explicit StreamedJson(nlohmann::json frame) : frame_(std::move(frame)) {}

  /// The value at `pointer` (a JSON pointer into the frame, e.g. "/data/points") is an array of
  /// `size` elements, element(i) made when it is written. `element` may be called from another
  /// thread than this one, once per element and write.
  void array(const std::string& pointer, std::size_t size, Element element);
  /// This value placed at `pointer` in `outer` (its arrays follow).
  StreamedJson within(nlohmann::json outer, const std::string& pointer) &&;

  /// Writes the text to `sink` in pieces of about `piece_bytes`; false when the sink refused one.
  bool write(const Sink& sink, std::size_t piece_bytes = std::size_t{1} << 16) const;
  /// The whole value, built (for small answers, the CLI and tests).
  nlohmann::json build() const;

 private:
  struct Array {
    std::string pointer;
    std::size_t size = 0;
    Element element;
  };
  nlohmann::json frame_;
  std::vector<Array> arrays_;
};

/// dump() as every answer is written: compact, invalid UTF-8 replaced.
std::string dumpJson(const nlohmann::json& value);

}  // namespace cast::api
