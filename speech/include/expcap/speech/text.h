// Text to morae and phonemes (paper 5.2 (2)). Japanese is mora-timed: a mora is a (consonant)
// (y) vowel syllable, the syllabic nasal N (ん), the first half of a doubled consonant Q (っ) or
// the lengthening of the previous vowel (ー). Input is kana (hiragana, katakana), romaji, or
// ordinary Japanese with kanji, read through MeCab's IPA dictionary (its pronunciation field, so
// the particle は is "wa").
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace expcap::speech {

enum class MoraKind {
  kSyllable,  // (C)V: "ka", "kya", "a"
  kNasal,     // the syllabic nasal N (ん)
  kSokuon,    // Q (っ): the closure of a doubled consonant
  kLong,      // ー: the previous vowel held one mora longer
  kPause,     // punctuation
};

struct Mora {
  MoraKind kind = MoraKind::kSyllable;
  // Consonant in Hepburn-like spelling: "" (none), "k", "sh", "ch", "ts", "ky", "f", ... (kSyllable)
  std::string consonant;
  // 'a', 'i', 'u', 'e' or 'o': the vowel of a kSyllable, or the vowel a kLong lengthens; 0 else.
  char vowel = 0;
  // The mora in katakana, as it is given to the synthesiser ("キャ", "ン", "ッ", "ー", "、", "。").
  std::string kana;
  // kPause only: true for a sentence end (。．！？ . ! ?), false for a phrase break (、， ,).
  bool sentence_end = false;

  bool operator==(const Mora&) const = default;
};

struct TextOptions {
  enum class Reader {
    kAuto,     // romaji when the text is ASCII letters and punctuation; else MeCab (kanji and kana)
    kLiteral,  // kana read as written (は is "ha"), romaji as romaji; kanji are not read
  };
  Reader reader = Reader::kAuto;
  // Folder of MeCab's IPA dictionary; empty = $EXPCAP_MECAB_DICDIR, else the one found at build time.
  std::string mecab_dicdir;
  void Check() const {}
};

struct Reading {
  std::vector<Mora> morae;
  // Pieces of the input that could not be read (e.g. a kanji MeCab does not know, a symbol),
  // skipped; the caller may warn.
  std::vector<std::string> unread;
};

// Reads `utf8` (throws Error for invalid UTF-8 or when nothing in it can be read).
Reading ReadText(std::string_view utf8, const TextOptions& options = {});

// The rules, exposed for tests and other front ends. Characters that are not kana or
// punctuation go to `unread` (when given) and are skipped.
std::vector<Mora> KanaToMorae(std::string_view utf8, std::vector<std::string>* unread = nullptr);
std::vector<Mora> RomajiToMorae(std::string_view text, std::vector<std::string>* unread = nullptr);

// MeCab's reading of `utf8` in katakana (IPA pronunciation field, punctuation kept), words it does
// not know as their surface form. Throws Error when the dictionary cannot be loaded.
std::string MecabPronunciation(std::string_view utf8, const std::string& dicdir = {});

// The morae as katakana text for the synthesiser.
std::string MoraeToKana(const std::vector<Mora>& morae);
// A readable spelling, morae joined by '.': "ko.N.ni.chi.wa", Q = "Q", ー = "-", a phrase break
// "_", a sentence end "__". Used by the tests and in the cues file.
std::string MoraeToRomaji(const std::vector<Mora>& morae);

// Whether a consonant closes the lips: the bilabials p, b, m (and their palatalised forms), paper
// 5.2 (3)(a).
bool IsLabial(std::string_view consonant);

}  // namespace expcap::speech
