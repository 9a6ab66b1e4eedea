#include "cast/api/streamed_json.hpp"

#include <algorithm>
#include <utility>

namespace cast::api {

using json = nlohmann::json;

std::string dumpJson(const json& value) {
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

void StreamedJson::array(const std::string& pointer, std::size_t size, Element element) {
  arrays_.push_back({pointer, size, std::move(element)});
}

StreamedJson StreamedJson::within(json outer, const std::string& pointer) && {
  outer[nlohmann::json::json_pointer(pointer)] = std::move(frame_);
  StreamedJson out(std::move(outer));
  for (Array& a : arrays_)
    out.arrays_.push_back({pointer + a.pointer, a.size, std::move(a.element)});
  return out;
}

json StreamedJson::build() const {
  nlohmann::json value = frame_;
  for (const Array& a : arrays_) {
    nlohmann::json items = nlohmann::json::array();
    for (std::size_t i = 0; i < a.size; ++i) items.push_back(a.element(i));
    value[nlohmann::json::json_pointer(a.pointer)] = std::move(items);
  }
  return value;
}

bool StreamedJson::write(const Sink& sink, std::size_t piece_bytes) const {
  // The frame with a placeholder string at each array, dumped; each placeholder's text is then
  // replaced by its array as it is written.
  nlohmann::json frame = frame_;
  std::vector<std::pair<std::size_t, std::size_t>> cuts;  // (offset in the text, array)
  std::vector<std::string> marks;
  for (std::size_t k = 0; k < arrays_.size(); ++k) {
    const std::string mark = "\u0001cast streamed array " + std::to_string(k) + "\u0001";
    frame[nlohmann::json::json_pointer(arrays_[k].pointer)] = mark;
    marks.push_back(dumpJson(mark));
  }
  const std::string text = dumpJson(frame);
  for (std::size_t k = 0; k < marks.size(); ++k) {
    const std::size_t at = text.find(marks[k]);
    if (at == std::string::npos || text.find(marks[k], at + 1) != std::string::npos) {
      return sink(dumpJson(build()));  // a frame that holds the mark itself: built whole
    }
    cuts.emplace_back(at, k);
  }
  std::sort(cuts.begin(), cuts.end());
  std::string piece;
  piece.reserve(piece_bytes + 4096);
  std::size_t from = 0;
  for (const auto& [at, k] : cuts) {
    piece.append(text, from, at - from);
    piece.push_back('[');
    const Array& a = arrays_[k];
    for (std::size_t i = 0; i < a.size; ++i) {
      if (i > 0) piece.push_back(',');
      piece += dumpJson(a.element(i));
      if (piece.size() >= piece_bytes) {
        if (!sink(piece)) return false;
        piece.clear();
      }
    }
    piece.push_back(']');
    from = at + marks[k].size();
  }
  piece.append(text, from, std::string::npos);
  return sink(piece);
}

}  // namespace cast::api
