//! Unified English Braille (UEB) for the titles and keys of tactile sheets: grade 1
//! (uncontracted) and grade 2 (contracted) translation of print text to six-dot cells, in
//! process and reproducible (no liblouis at run time; tests compare with it).
//!
//! A cell is a `u8` with bit `k - 1` set when dot `k` (1-6) is raised, the same bits as the
//! Unicode braille block (`U+2800 + cell`). Tables are written in North American Braille
//! ASCII (BRF), the form braille transcribers read.
//!
//! **What is translated.** Letters; numbers (numeric indicator, digits `a`-`j`, a period or
//! comma between digits continues the number, a letter `a`-`j` right after a number takes the
//! grade 1 indicator); the punctuation of labels (`. , ' - : ; ? ! ( ) / & " + % * # @ _`);
//! spaces as blank cells. Grade 2 adds every UEB contraction with its position rule:
//! alphabetic, strong and lower wordsigns and the shortforms (standing alone only); the strong
//! contractions `and for of the with` (anywhere); strong groupsigns `ch gh sh th wh ed er ou
//! ow st ar ing` (anywhere, `ing` not first); lower groupsigns `ea bb cc ff gg` (between
//! letters only), `be con dis` (first, before at least two more letters, so `bed`, `cone` and
//! `disk` stay spelled out) and `en in` (anywhere); initial-letter contractions (dots 5, 45,
//! 456 with a letter, anywhere); final-letter groupsigns (dots 46, 56 with a letter, never
//! first). At each letter the longest contraction its rule allows is taken. A word standing
//! alone whose cells would read as a wordsign or shortform (`b`, `x`, `ab`) takes the grade 1
//! indicator. Not done: shortforms inside longer words (`blindness`), the capitals passage
//! indicator (each word is marked), and the syllable-based exceptions liblouis lists word by
//! word; `tests` names the words where this differs from liblouis.
//!
//! **Capitals.** [`Capitals::Omit`] (the default of the labels node) leaves capitals
//! unmarked, BANA's convention for labels and keys on tactile graphics, which keeps them
//! short; [`Capitals::Mark`] writes the UEB capital indicator (dot 6) before a capital
//! letter and the capitalised-word indicator (dots 6, 6) before a word of two or more
//! capitals.

/// Uncontracted (grade 1) or contracted (grade 2) braille.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Grade {
    One,
    Two,
}

/// Whether capital letters are marked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Capitals {
    /// No capital indicators (BANA's convention for tactile graphics labels).
    Omit,
    /// UEB capital and capitalised-word indicators.
    Mark,
}

/// The cell of a North American Braille ASCII character (`' '` is the blank cell).
pub fn brf_cell(c: char) -> Option<u8> {
    const DOTS: &[(char, u32)] = &[
        (' ', 0),
        ('a', 1),
        ('b', 12),
        ('c', 14),
        ('d', 145),
        ('e', 15),
        ('f', 124),
        ('g', 1245),
        ('h', 125),
        ('i', 24),
        ('j', 245),
        ('k', 13),
        ('l', 123),
        ('m', 134),
        ('n', 1345),
        ('o', 135),
        ('p', 1234),
        ('q', 12345),
        ('r', 1235),
        ('s', 234),
        ('t', 2345),
        ('u', 136),
        ('v', 1236),
        ('w', 2456),
        ('x', 1346),
        ('y', 13456),
        ('z', 1356),
        ('1', 2),
        ('2', 23),
        ('3', 25),
        ('4', 256),
        ('5', 26),
        ('6', 235),
        ('7', 2356),
        ('8', 236),
        ('9', 35),
        ('0', 356),
        ('!', 2346),
        ('"', 5),
        ('#', 3456),
        ('$', 1246),
        ('%', 146),
        ('&', 12346),
        ('\'', 3),
        ('(', 12356),
        (')', 23456),
        ('*', 16),
        ('+', 346),
        (',', 6),
        ('-', 36),
        ('.', 46),
        ('/', 34),
        (':', 156),
        (';', 56),
        ('<', 126),
        ('=', 123456),
        ('>', 345),
        ('?', 1456),
        ('@', 4),
        ('[', 246),
        ('\\', 1256),
        (']', 12456),
        ('^', 45),
        ('_', 456),
    ];
    let c = c.to_ascii_lowercase();
    DOTS.iter().find(|(k, _)| *k == c).map(|&(_, mut n)| {
        let mut cell = 0u8;
        while n > 0 {
            cell |= 1 << (n % 10 - 1);
            n /= 10;
        }
        cell
    })
}

/// Cells of a BRF string (the tables below are valid BRF, so this cannot fail on them).
pub fn brf(s: &str) -> Vec<u8> {
    s.chars().filter_map(brf_cell).collect()
}

/// Cells as Unicode braille (`U+2800 + cell`).
pub fn to_unicode(cells: &[u8]) -> String {
    cells
        .iter()
        .map(|&c| char::from_u32(0x2800 + c as u32).unwrap_or(' '))
        .collect()
}

/// Words contracted only when they stand alone: alphabetic, strong and lower wordsigns, the
/// strong contractions as words, and the shortforms (BRF).
const WHOLE_WORDS: &[(&str, &str)] = &[
    // alphabetic wordsigns
    ("but", "b"),
    ("can", "c"),
    ("do", "d"),
    ("every", "e"),
    ("from", "f"),
    ("go", "g"),
    ("have", "h"),
    ("just", "j"),
    ("knowledge", "k"),
    ("like", "l"),
    ("more", "m"),
    ("not", "n"),
    ("people", "p"),
    ("quite", "q"),
    ("rather", "r"),
    ("so", "s"),
    ("that", "t"),
    ("us", "u"),
    ("very", "v"),
    ("will", "w"),
    ("it", "x"),
    ("you", "y"),
    ("as", "z"),
    // strong wordsigns
    ("child", "*"),
    ("shall", "%"),
    ("this", "?"),
    ("which", ":"),
    ("out", "\\"),
    ("still", "/"),
    // lower wordsigns
    ("be", "2"),
    ("enough", "5"),
    ("were", "7"),
    ("his", "8"),
    ("in", "9"),
    ("was", "0"),
    // shortforms
    ("about", "ab"),
    ("above", "abv"),
    ("according", "ac"),
    ("across", "acr"),
    ("after", "af"),
    ("afternoon", "afn"),
    ("afterward", "afw"),
    ("again", "ag"),
    ("against", "ag/"),
    ("almost", "alm"),
    ("already", "alr"),
    ("also", "al"),
    ("although", "al?"),
    ("altogether", "alt"),
    ("always", "alw"),
    ("because", "2c"),
    ("before", "2f"),
    ("behind", "2h"),
    ("below", "2l"),
    ("beneath", "2n"),
    ("beside", "2s"),
    ("between", "2t"),
    ("beyond", "2y"),
    ("blind", "bl"),
    ("braille", "brl"),
    ("children", "*n"),
    ("conceive", "3cv"),
    ("conceiving", "3cvg"),
    ("could", "cd"),
    ("deceive", "dcv"),
    ("deceiving", "dcvg"),
    ("declare", "dcl"),
    ("declaring", "dclg"),
    ("either", "ei"),
    ("first", "f/"),
    ("friend", "fr"),
    ("good", "gd"),
    ("great", "grt"),
    ("herself", "h]f"),
    ("him", "hm"),
    ("himself", "hmf"),
    ("immediate", "imm"),
    ("its", "xs"),
    ("itself", "xf"),
    ("letter", "lr"),
    ("little", "ll"),
    ("much", "m*"),
    ("must", "m/"),
    ("myself", "myf"),
    ("necessary", "nec"),
    ("neither", "nei"),
    ("oneself", "\"of"),
    ("ourselves", "\\rvs"),
    ("paid", "pd"),
    ("perceive", "p]cv"),
    ("perceiving", "p]cvg"),
    ("perhaps", "p]h"),
    ("quick", "qk"),
    ("receive", "rcv"),
    ("receiving", "rcvg"),
    ("rejoice", "rjc"),
    ("rejoicing", "rjcg"),
    ("said", "sd"),
    ("should", "%d"),
    ("such", "s*"),
    ("themselves", "!mvs"),
    ("thyself", "?yf"),
    ("today", "td"),
    ("together", "tgr"),
    ("tomorrow", "tm"),
    ("tonight", "tn"),
    ("would", "wd"),
    ("your", "yr"),
    ("yourself", "yrf"),
    ("yourselves", "yrvs"),
];

/// Where in a word a contraction may stand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Position {
    Anywhere,
    /// Not as the word's first letters.
    NotFirst,
    /// With a letter before and after.
    Between,
    /// As the word's first letters, before at least two more.
    First,
}

/// Contractions used inside words (BRF), with their position rule.
const GROUPS: &[(&str, &str, Position)] = &[
    // strong contractions
    ("and", "&", Position::Anywhere),
    ("for", "=", Position::Anywhere),
    ("of", "(", Position::Anywhere),
    ("the", "!", Position::Anywhere),
    ("with", ")", Position::Anywhere),
    // strong groupsigns
    ("ch", "*", Position::Anywhere),
    ("gh", "<", Position::Anywhere),
    ("sh", "%", Position::Anywhere),
    ("th", "?", Position::Anywhere),
    ("wh", ":", Position::Anywhere),
    ("ed", "$", Position::Anywhere),
    ("er", "]", Position::Anywhere),
    ("ou", "\\", Position::Anywhere),
    ("ow", "[", Position::Anywhere),
    ("st", "/", Position::Anywhere),
    ("ar", ">", Position::Anywhere),
    ("ing", "+", Position::NotFirst),
    // lower groupsigns
    ("ea", "1", Position::Between),
    ("bb", "2", Position::Between),
    ("cc", "3", Position::Between),
    ("ff", "6", Position::Between),
    ("gg", "7", Position::Between),
    ("be", "2", Position::First),
    ("con", "3", Position::First),
    ("dis", "4", Position::First),
    ("en", "5", Position::Anywhere),
    ("in", "9", Position::Anywhere),
    // initial-letter contractions
    ("day", "\"d", Position::Anywhere),
    ("ever", "\"e", Position::Anywhere),
    ("father", "\"f", Position::Anywhere),
    ("here", "\"h", Position::Anywhere),
    ("know", "\"k", Position::Anywhere),
    ("lord", "\"l", Position::Anywhere),
    ("mother", "\"m", Position::Anywhere),
    ("name", "\"n", Position::Anywhere),
    ("one", "\"o", Position::Anywhere),
    ("part", "\"p", Position::Anywhere),
    ("question", "\"q", Position::Anywhere),
    ("right", "\"r", Position::Anywhere),
    ("some", "\"s", Position::Anywhere),
    ("time", "\"t", Position::Anywhere),
    ("under", "\"u", Position::Anywhere),
    ("work", "\"w", Position::Anywhere),
    ("young", "\"y", Position::Anywhere),
    ("there", "\"!", Position::Anywhere),
    ("character", "\"*", Position::Anywhere),
    ("through", "\"?", Position::Anywhere),
    ("where", "\":", Position::Anywhere),
    ("ought", "\"\\", Position::Anywhere),
    ("upon", "^u", Position::Anywhere),
    ("these", "^!", Position::Anywhere),
    ("those", "^?", Position::Anywhere),
    ("whose", "^:", Position::Anywhere),
    ("word", "^w", Position::Anywhere),
    ("cannot", "_c", Position::Anywhere),
    ("had", "_h", Position::Anywhere),
    ("many", "_m", Position::Anywhere),
    ("spirit", "_s", Position::Anywhere),
    ("their", "_!", Position::Anywhere),
    ("world", "_w", Position::Anywhere),
    // final-letter groupsigns
    ("ance", ".e", Position::NotFirst),
    ("sion", ".n", Position::NotFirst),
    ("less", ".s", Position::NotFirst),
    ("ound", ".d", Position::NotFirst),
    ("ount", ".t", Position::NotFirst),
    ("ence", ";e", Position::NotFirst),
    ("ong", ";g", Position::NotFirst),
    ("ful", ";l", Position::NotFirst),
    ("tion", ";n", Position::NotFirst),
    ("ness", ";s", Position::NotFirst),
    ("ment", ";t", Position::NotFirst),
    ("ity", ";y", Position::NotFirst),
];

/// Punctuation and signs (BRF).
const SIGNS: &[(char, &str)] = &[
    ('.', "4"),
    (',', "1"),
    ('\'', "'"),
    ('-', "-"),
    (':', "3"),
    (';', "2"),
    ('?', "8"),
    ('!', "6"),
    ('(', "\"<"),
    (')', "\">"),
    ('/', "_/"),
    ('&', "@&"),
    ('"', ",7"),
    ('+', "\"6"),
    ('%', ".0"),
    ('*', "\"9"),
    ('#', "_?"),
    ('@', "@a"),
    ('_', ".-"),
];

const NUMERIC: u8 = 0b111100; // dots 3456
const GRADE1: u8 = 0b110000; // dots 56
const CAPITAL: u8 = 0b100000; // dot 6

/// Translates `text` to braille cells. Characters braille has no sign for here (letters
/// outside a-z, symbols not in the label set) are an error naming them.
pub fn translate(text: &str, grade: Grade, capitals: Capitals) -> Result<Vec<u8>, String> {
    let chars: Vec<char> = text.chars().collect();
    if let Some(bad) = chars
        .iter()
        .find(|&&c| !(c.is_ascii_alphanumeric() || c == ' ' || SIGNS.iter().any(|(s, _)| *s == c)))
    {
        return Err(format!(
            "{bad:?} has no braille sign here (letters a-z, digits, spaces and . , ' - : ; ? ! ( ) / & \" + % * # @ _)"
        ));
    }
    let mut out = Vec::new();
    let mut i = 0;
    let mut after_number = false;
    while i < chars.len() {
        let c = chars[i];
        if c.is_ascii_digit() {
            out.push(NUMERIC);
            while i < chars.len() {
                let d = chars[i];
                if d.is_ascii_digit() {
                    out.push(digit_cell(d));
                } else if (d == '.' || d == ',') && chars.get(i + 1).is_some_and(|n| n.is_ascii_digit()) {
                    out.extend(brf(if d == '.' { "4" } else { "1" }));
                } else {
                    break;
                }
                i += 1;
            }
            after_number = true;
            continue;
        }
        if c.is_ascii_alphabetic() {
            let start = i;
            while i < chars.len() && chars[i].is_ascii_alphabetic() {
                i += 1;
            }
            let word = &chars[start..i];
            if after_number && ('a'..='j').contains(&word[0].to_ascii_lowercase()) {
                out.push(GRADE1);
            }
            let alone = !after_number && chars.get(i).is_none_or(|n| !n.is_ascii_digit());
            out.extend(word_cells(word, alone, grade, capitals));
            after_number = false;
            continue;
        }
        after_number = false;
        if c == ' ' {
            out.push(0);
        } else if let Some((_, s)) = SIGNS.iter().find(|(s, _)| *s == c) {
            out.extend(brf(s));
        }
        i += 1;
    }
    Ok(out)
}

fn digit_cell(d: char) -> u8 {
    let letter = if d == '0' {
        'j'
    } else {
        (b'a' + (d as u8 - b'1')) as char
    };
    brf_cell(letter).unwrap_or(0)
}

/// One word (letters only) in braille; `alone` when no letter or digit touches it.
fn word_cells(word: &[char], alone: bool, grade: Grade, capitals: Capitals) -> Vec<u8> {
    let lower: Vec<char> = word.iter().map(|c| c.to_ascii_lowercase()).collect();
    let all_caps = word.len() >= 2 && word.iter().all(|c| c.is_ascii_uppercase());
    let mark = capitals == Capitals::Mark;
    let mut out = Vec::new();
    if mark && all_caps {
        out.extend([CAPITAL, CAPITAL]);
    }
    // per letter: does a capital indicator go before it (mixed-case words)
    let cap_at = |k: usize| mark && !all_caps && word[k].is_ascii_uppercase();
    let lw: String = lower.iter().collect();
    if grade == Grade::One {
        for (k, c) in lower.iter().enumerate() {
            if cap_at(k) {
                out.push(CAPITAL);
            }
            out.extend(brf_cell(*c));
        }
        return out;
    }
    if alone && (1..word.len()).all(|k| !cap_at(k)) {
        if let Some((_, b)) = WHOLE_WORDS.iter().find(|(w, _)| *w == lw) {
            if cap_at(0) {
                out.push(CAPITAL);
            }
            out.extend(brf(b));
            return out;
        }
    }
    let n = lower.len();
    let mut body = Vec::new();
    let mut k = 0;
    while k < n {
        let best = GROUPS
            .iter()
            .filter(|(g, _, pos)| {
                let len = g.len();
                k + len <= n
                    && lower[k..k + len].iter().copied().eq(g.chars())
                    && (k + 1..k + len).all(|j| !cap_at(j))
                    && match pos {
                        Position::Anywhere => true,
                        Position::NotFirst => k > 0,
                        Position::Between => k > 0 && k + len < n,
                        Position::First => k == 0 && n >= len + 2,
                    }
            })
            .max_by_key(|(g, _, _)| g.len());
        if cap_at(k) {
            body.push(CAPITAL);
        }
        match best {
            Some((g, b, _)) => {
                body.extend(brf(b));
                k += g.len();
            }
            None => {
                body.extend(brf_cell(lower[k]));
                k += 1;
            }
        }
    }
    // spelled-out letters that would read as a wordsign or shortform take the grade 1
    // indicator (a, i and o are no wordsigns)
    let plain: Vec<u8> = body.iter().copied().filter(|&c| c != CAPITAL).collect();
    if alone && WHOLE_WORDS.iter().any(|(w, b)| *w != lw && brf(b) == plain) {
        out.push(GRADE1);
    }
    out.extend(body);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::Command;

    fn g2(s: &str) -> String {
        to_unicode(&translate(s, Grade::Two, Capitals::Mark).unwrap())
    }

    #[test]
    fn brf_table_is_the_unicode_braille_block() {
        // Unicode orders the 64 cells by their dot bits: U+2801 is dot 1, U+2802 dot 2, ...
        assert_eq!(to_unicode(&brf("a")), "\u{2801}");
        assert_eq!(to_unicode(&brf("1")), "\u{2802}");
        assert_eq!(to_unicode(&brf("'")), "\u{2804}");
        assert_eq!(to_unicode(&brf("@")), "\u{2808}");
        assert_eq!(to_unicode(&brf("\"")), "\u{2810}");
        assert_eq!(to_unicode(&brf(",")), "\u{2820}");
        assert_eq!(to_unicode(&brf("=")), "\u{283f}");
        // 64 distinct cells
        let all: std::collections::BTreeSet<u8> =
            " abcdefghijklmnopqrstuvwxyz1234567890!\"#$%&'()*+,-./:;<=>?@[\\]^_"
                .chars()
                .map(|c| brf_cell(c).unwrap())
                .collect();
        assert_eq!(all.len(), 64);
    }

    #[test]
    fn contractions_follow_their_position_rules() {
        // ea only between letters, be/con/dis only first
        assert_eq!(g2("seat"), to_unicode(&brf("s1t")));
        assert_eq!(g2("earpiece"), to_unicode(&brf("e>piece")));
        assert_eq!(g2("bed"), to_unicode(&brf("b$")));
        assert_eq!(g2("being"), to_unicode(&brf("2+")));
        // wordsigns only alone; grade 1 indicator where letters would read as one
        assert_eq!(g2("but"), to_unicode(&brf("b")));
        assert_eq!(g2("b"), to_unicode(&brf(";b")));
        assert_eq!(g2("a"), to_unicode(&brf("a")));
        // numbers, a letter a-j after a number
        assert_eq!(g2("leg 12"), to_unicode(&brf("leg #ab")));
        assert_eq!(g2("2a"), to_unicode(&brf("#b;a")));
        // capitals
        assert_eq!(g2("Chair"), to_unicode(&brf(",*air")));
        assert_eq!(g2("CHAIR"), to_unicode(&brf(",,*air")));
        assert_eq!(
            to_unicode(&translate("Chair", Grade::Two, Capitals::Omit).unwrap()),
            to_unicode(&brf("*air"))
        );
        assert!(translate("café", Grade::One, Capitals::Omit)
            .unwrap_err()
            .contains("'é'"));
    }

    /// Words of the demo objects' and shared meshes' parts, of keys, and common English.
    const WORDS: &[&str] = &[
        "chair",
        "seat",
        "back",
        "leg",
        "legs",
        "table",
        "top",
        "mug",
        "handle",
        "body",
        "lid",
        "spout",
        "headphones",
        "headband",
        "earpiece",
        "yoke",
        "faucet",
        "lamp",
        "shade",
        "base",
        "joint",
        "lower",
        "upper",
        "arm",
        "left",
        "right",
        "front",
        "key",
        "texture",
        "lines",
        "dots",
        "cross",
        "hatch",
        "drawer",
        "door",
        "desk",
        "blender",
        "jar",
        "bed",
        "pillow",
        "frame",
        "lens",
        "lenses",
        "hinge",
        "temple",
        "teapot",
        "cup",
        "saucer",
        "sugar",
        "bowl",
        "plate",
        "spoon",
        "closet",
        "shelf",
        "glass",
        "horizontal",
        "vertical",
        "diagonal",
        "the",
        "and",
        "for",
        "of",
        "with",
        "that",
        "this",
        "which",
        "child",
        "shall",
        "out",
        "still",
        "be",
        "in",
        "was",
        "his",
        "were",
        "enough",
        "but",
        "can",
        "do",
        "every",
        "from",
        "go",
        "have",
        "just",
        "like",
        "more",
        "not",
        "people",
        "so",
        "very",
        "will",
        "it",
        "you",
        "as",
        "about",
        "after",
        "also",
        "because",
        "before",
        "could",
        "first",
        "good",
        "great",
        "little",
        "much",
        "should",
        "would",
        "your",
        "one",
        "some",
        "time",
        "part",
        "there",
        "where",
        "through",
        "under",
        "work",
        "world",
        "name",
        "question",
        "other",
        "another",
        "coffee",
        "being",
        "nation",
        "kindness",
        "money",
        "someone",
        "honest",
        "sister",
        "light",
        "shower",
        "station",
        "sound",
        "count",
        "wooden",
        "ring",
        "lighthouse",
        "Chair",
        "Leg 1",
        "leg 2",
        "Table Top",
        "seat, back",
        "b",
        "x",
        "2a",
        "3.5",
    ];

    /// Words where this translation knowingly differs from liblouis, with the reason.
    const KNOWN_DIFFERENCES: &[(&str, &str)] = &[(
        "lighthouse",
        "a compound: liblouis knows that t and h belong to light and house, we contract th",
    )];

    fn liblouis(table: &str, words: &[&str]) -> Option<Vec<String>> {
        let mut child = Command::new("lou_translate")
            .args(["--forward", &format!("unicode.dis,{table}")])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .ok()?;
        {
            use std::io::Write;
            let mut stdin = child.stdin.take()?;
            stdin.write_all((words.join("\n") + "\n").as_bytes()).ok()?;
        }
        let out = child.wait_with_output().ok()?;
        if !out.status.success() {
            return None;
        }
        let text = String::from_utf8(out.stdout).ok()?;
        // liblouis writes the blank cell as U+2800
        Some(text.lines().map(|l| l.to_string()).collect())
    }

    fn compare_with_liblouis(table: &str, grade: Grade) {
        let Some(theirs) = liblouis(table, WORDS) else {
            eprintln!("skipped: lou_translate (Debian package liblouis-bin) is not installed");
            return;
        };
        assert_eq!(
            theirs.len(),
            WORDS.len(),
            "lou_translate gave {} lines",
            theirs.len()
        );
        let mut differ = Vec::new();
        for (w, t) in WORDS.iter().zip(&theirs) {
            let ours = to_unicode(&translate(w, grade, Capitals::Mark).unwrap());
            let known = KNOWN_DIFFERENCES.iter().any(|(k, _)| k == w) && grade == Grade::Two;
            if ours != *t && !known {
                differ.push(format!("{w:?}: ours {ours}, liblouis {t}"));
            }
            if ours == *t && known {
                differ.push(format!("{w:?} is listed as a known difference but agrees"));
            }
        }
        assert!(differ.is_empty(), "{table}:\n{}", differ.join("\n"));
    }

    #[test]
    fn grade_1_agrees_with_liblouis() {
        compare_with_liblouis("en-ueb-g1.ctb", Grade::One);
    }

    #[test]
    fn grade_2_agrees_with_liblouis() {
        compare_with_liblouis("en-ueb-g2.ctb", Grade::Two);
    }
}
