// Private to speech/: MeCab's C API (mecab.h) wrapped once. A Tagger owns one mecab_t, created with
// the IPA dictionary and released by mecab_destroy; ownership is taken only after mecab_new2
// succeeded.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace expcap::speech::mecab {

struct Token {
  std::string surface;        // the word as written
  std::string pronunciation;  // katakana (IPA field 9), or the surface for a word MeCab does not know
  bool known = false;         // false: an unknown word (surface used)
};

// Tokens of `utf8` with their pronunciation. `dicdir` empty: $EXPCAP_MECAB_DICDIR, else the IPA
// dictionary found at build time. Throws Error when the dictionary cannot be loaded.
std::vector<Token> Tokenize(std::string_view utf8, const std::string& dicdir);

}  // namespace expcap::speech::mecab
