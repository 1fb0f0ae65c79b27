#include "codec/json_body.hpp"

#include <algorithm>
#include <cctype>
#include <set>
#include <vector>

#include "core/error.hpp"

namespace sindyrl {
namespace {

using nlohmann::json;

// Where the parser is, so a bad number can be named by its path.
class PathTracker {
 public:
  bool operator()(int /*depth*/, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::key: {
        Frame& f = frames_.back();
        f.key = parsed.get<std::string>();
        // The last one would win silently: a client's typo or a smuggled override.
        if (!f.keys.insert(f.key).second) {
          ThrowInvalid(Path() + " is given more than once; each key may appear once per object");
        }
        break;
      }
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start:
        CountElement();
        frames_.push_back(Frame{event == json::parse_event_t::array_start, "", -1, {}});
        if (frames_.size() > kMaxJsonDepth) {
          throw InvalidJson("the body nests deeper than " + std::to_string(kMaxJsonDepth) +
                            " levels");
        }
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        frames_.pop_back();
        break;
      case json::parse_event_t::value:
        CountElement();
        break;
    }
    return true;
  }

  // The path of the value being read when the parser stopped.
  std::string Path() const {
    if (frames_.empty()) return "the body";
    std::string path;
    for (size_t i = 0; i < frames_.size(); ++i) {
      const Frame& f = frames_[i];
      if (f.array) {
        // The innermost array has not counted the element that failed yet.
        const long index = i + 1 == frames_.size() ? f.index + 1 : f.index;
        path.append("[").append(std::to_string(index)).append("]");
      } else if (!f.key.empty()) {
        // A key is the client's text: a NUL in it would cut the message.
        path += (path.empty() ? "" : ".") + ShownText(f.key, 40);
      }
    }
    return path.empty() ? "the body" : path;
  }

 private:
  struct Frame {
    bool array = false;
    std::string key;
    long index = -1;
    std::set<std::string> keys;  // of an object, so far
  };
  void CountElement() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
  }
  std::vector<Frame> frames_;
};

// "[json.exception.parse_error.101] parse error at ..." → "parse error at ...".
std::string Strip(const std::string& what) {
  const size_t close = what.find("] ");
  return what.rfind("[json.exception.", 0) == 0 && close != std::string::npos
             ? what.substr(close + 2)
             : what;
}

// The word around byte offset `pos` (a bare literal such as NaN or -Infinity).
std::string WordAt(const std::string& body, size_t pos) {
  const auto word = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == '.';
  };
  pos = std::min(pos, body.size());
  size_t begin = pos, end = pos;
  while (begin > 0 && word(body[begin - 1])) --begin;
  while (end < body.size() && word(body[end])) ++end;
  return body.substr(begin, std::min<size_t>(end - begin, 40));
}

bool IsNonFiniteLiteral(std::string word) {
  if (!word.empty() && (word[0] == '-' || word[0] == '+')) word.erase(0, 1);
  std::transform(word.begin(), word.end(), word.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return word == "nan" || word == "inf" || word == "infinity";
}

}  // namespace

json ParseJsonBody(const std::string& body, bool empty_is_object) {
  // nlohmann's lexer takes a NUL for the end of the input (it reads C strings too), so what
  // follows one would be ignored. JSON allows no NUL anywhere, not even inside a string.
  if (const size_t nul = body.find('\0'); nul != std::string::npos) {
    throw InvalidJson("the body is not valid JSON: a NUL byte at offset " + std::to_string(nul) +
                      " (JSON text holds none, not even in a string)");
  }
  const bool blank =
      std::all_of(body.begin(), body.end(), [](unsigned char c) { return std::isspace(c) != 0; });
  if (blank) {
    if (empty_is_object) return json::object();
    throw InvalidJson("the body is empty; this request needs a JSON object");
  }
  PathTracker tracker;
  try {
    // The callback is copied by the parser; keep the state outside it.
    return json::parse(body, [&tracker](int depth, json::parse_event_t event, json& parsed) {
      return tracker(depth, event, parsed);
    });
  } catch (const json::out_of_range& e) {
    // Only number overflow ("1e400") is reported this way while parsing.
    ThrowInvalid(tracker.Path() + " is out of range (" + Strip(e.what()) +
                 "); numbers must be finite");
  } catch (const json::parse_error& e) {
    const std::string word = WordAt(body, e.byte > 0 ? e.byte - 1 : 0);
    if (IsNonFiniteLiteral(word)) {
      ThrowInvalid(tracker.Path() + " is " + word + "; numbers must be finite");
    }
    throw InvalidJson("the body is not valid JSON: " + Strip(e.what()));
  }
}

}  // namespace sindyrl
