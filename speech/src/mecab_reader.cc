#include "mecab_reader.h"

#include <mecab.h>

#include <cstdlib>

#include "expcap/base/error.h"

namespace expcap::speech::mecab {
namespace {

struct TaggerDeleter {
  void operator()(mecab_t* m) const { mecab_destroy(m); }
};
using TaggerPtr = std::unique_ptr<mecab_t, TaggerDeleter>;

std::string DictionaryDir(const std::string& dicdir) {
  if (!dicdir.empty()) return dicdir;
  if (const char* env = std::getenv("EXPCAP_MECAB_DICDIR"); env != nullptr && *env != '\0') return env;
  return EXPCAP_MECAB_IPADIC_DIR;
}

TaggerPtr MakeTagger(const std::string& dicdir) {
  // -r /dev/null: no mecabrc is needed (the dictionary is named); -d: the IPA dictionary.
  const std::string args = "-r /dev/null -d " + DictionaryDir(dicdir);
  mecab_t* raw = mecab_new2(args.c_str());
  if (raw == nullptr) {
    const char* why = mecab_strerror(nullptr);
    throw Error("cannot load MeCab's dictionary " + DictionaryDir(dicdir) + " (" +
                (why != nullptr ? why : "unknown error") + "); install mecab-ipadic-utf8 or set " +
                "EXPCAP_MECAB_DICDIR");
  }
  return TaggerPtr(raw);
}

// Field `index` (0-based) of MeCab's comma-separated feature string, or "" when absent or "*".
std::string Field(const char* feature, int index) {
  std::string_view f = feature != nullptr ? feature : "";
  for (int k = 0; k < index; ++k) {
    const size_t comma = f.find(',');
    if (comma == std::string_view::npos) return "";
    f.remove_prefix(comma + 1);
  }
  const std::string value(f.substr(0, f.find(',')));
  return value == "*" ? "" : value;
}

}  // namespace

std::vector<Token> Tokenize(std::string_view utf8, const std::string& dicdir) {
  TaggerPtr tagger = MakeTagger(dicdir);
  const mecab_node_t* node = mecab_sparse_tonode2(tagger.get(), utf8.data(), utf8.size());
  if (node == nullptr) {
    const char* why = mecab_strerror(tagger.get());
    throw Error(std::string("MeCab could not analyse the text (") + (why != nullptr ? why : "?") + ")");
  }
  std::vector<Token> tokens;
  for (; node != nullptr; node = node->next) {
    if (node->stat == MECAB_BOS_NODE || node->stat == MECAB_EOS_NODE) continue;
    Token t;
    t.surface.assign(node->surface, node->length);
    // IPA dictionary features: POS, 3 sub-POS, conjugation type and form, base form, reading,
    // pronunciation (index 8). Unknown words carry only the first 7.
    const std::string pronunciation = node->stat == MECAB_UNK_NODE ? "" : Field(node->feature, 8);
    t.known = !pronunciation.empty();
    t.pronunciation = t.known ? pronunciation : t.surface;
    tokens.push_back(std::move(t));
  }
  return tokens;
}

}  // namespace expcap::speech::mecab
