//! Checks and rewriting of URDF text before urdf-rs reads it: the element
//! nesting cap and the grouping of the children of each `<link>`.

use std::borrow::Cow;

use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

use crate::ModelError;

/// Deepest element nesting accepted in a URDF: 64 levels (`<robot>` is
/// level 1). URDFs nest about 5 levels (`robot`, `link`, `visual`,
/// `geometry`, `box`); the XML reader under urdf-rs recurses once per level
/// and would overflow the stack on documents nested thousands of levels
/// deep, so deeper documents are refused before they are parsed.
pub const MAX_XML_DEPTH: usize = 64;

/// Refuses text whose elements nest deeper than `max` levels, with the line
/// of the first start tag beyond it: `source: XML nested deeper than 64
/// levels (line L)`.
///
/// This is a scan of the text, not a parse: comments, CDATA sections,
/// processing instructions, declarations (with an internal DTD subset) and
/// quoted attribute values are skipped, every other `<name ...>` opens a
/// level unless it ends in `/>`, and every `</...>` closes one. On
/// well-formed XML this is the element depth; on malformed text it is an
/// upper bound of what a parser would build before giving up.
pub(crate) fn check_depth(xml: &str, max: usize, source: &str) -> Result<(), ModelError> {
    let b = xml.as_bytes();
    let mut depth = 0usize;
    let mut i = 0;
    while let Some(k) = find_byte(b, b'<', i) {
        let rest = &b[k..];
        i = if rest.starts_with(b"<!--") {
            after(b, b"-->", k + 4)
        } else if rest.starts_with(b"<![CDATA[") {
            after(b, b"]]>", k + 9)
        } else if rest.starts_with(b"<?") {
            after(b, b"?>", k + 2)
        } else if rest.starts_with(b"<!") {
            after_declaration(b, k + 2)
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            after_tag(b, k + 2).0
        } else {
            let (next, empty) = after_tag(b, k + 1);
            if !empty {
                depth += 1;
                if depth > max {
                    let line = b[..k].iter().filter(|c| **c == b'\n').count() + 1;
                    return Err(ModelError::Parse {
                        path: source.to_owned(),
                        message: format!("XML nested deeper than {max} levels (line {line})"),
                    });
                }
            }
            next
        };
    }
    Ok(())
}

fn find_byte(b: &[u8], c: u8, from: usize) -> Option<usize> {
    b.get(from..)?
        .iter()
        .position(|x| *x == c)
        .map(|k| from + k)
}

/// The index just after the first `pat` at or after `from` (the end of the
/// text when there is none).
fn after(b: &[u8], pat: &[u8], from: usize) -> usize {
    b.get(from..)
        .and_then(|s| s.windows(pat.len()).position(|w| w == pat))
        .map_or(b.len(), |k| from + k + pat.len())
}

/// The index just after the `>` that closes a tag whose name starts at
/// `from` (quoted attribute values may contain `>`), and whether the tag
/// ends in `/>`.
fn after_tag(b: &[u8], from: usize) -> (usize, bool) {
    let mut quote = None;
    let mut i = from;
    while i < b.len() {
        let c = b[i];
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == b'"' || c == b'\'' => quote = Some(c),
            None if c == b'>' => return (i + 1, i > from && b[i - 1] == b'/'),
            None => {}
        }
        i += 1;
    }
    (b.len(), false)
}

/// The index just after a `<!...>` declaration starting at `from` (after
/// the `<!`): quoted strings, comments and an internal subset in `[...]`
/// are skipped.
fn after_declaration(b: &[u8], from: usize) -> usize {
    let mut brackets = 0usize;
    let mut i = from;
    while i < b.len() {
        match b[i] {
            q @ (b'"' | b'\'') => {
                i = find_byte(b, q, i + 1).map_or(b.len(), |e| e + 1);
                continue;
            }
            b'<' if b[i..].starts_with(b"<!--") => {
                i = after(b, b"-->", i + 4);
                continue;
            }
            b'[' => brackets += 1,
            b']' => brackets = brackets.saturating_sub(1),
            b'>' if brackets == 0 => return i + 1,
            _ => {}
        }
        i += 1;
    }
    b.len()
}

/// Where a child of a `<link>` goes: inertial, then visuals, then
/// collisions, then anything else.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Group {
    Inertial,
    Visual,
    Collision,
    Other,
}

fn group_of(e: &BytesStart<'_>) -> Group {
    match e.local_name().as_ref() {
        b"inertial" => Group::Inertial,
        b"visual" => Group::Visual,
        b"collision" => Group::Collision,
        _ => Group::Other,
    }
}

/// A direct child element of a `<link>`: its group, the byte offset where
/// the text before it starts (the end of the previous child, or of the
/// link's start tag) and where the child starts and ends.
#[derive(Debug, Clone, Copy)]
struct Child {
    group: Group,
    lead: usize,
    start: usize,
    end: usize,
}

/// A `<link>` element being read.
#[derive(Debug)]
struct LinkScan {
    name: String,
    children: Vec<Child>,
    /// The child whose end tag is pending.
    open: Option<(Group, usize, usize)>,
    /// The end of the last child (or of the start tag).
    last: usize,
}

/// The text with the children of every `<link>` (a child of the root
/// element) regrouped as urdf-rs needs them: the `<inertial>`, then every
/// `<visual>`, then every `<collision>`, then other elements, each group in
/// file order. Each child moves with the text and comments just before it
/// and keeps its bytes; everything else stays where it is (the number of
/// lines too). Text that needs no regrouping is returned as it is.
///
/// Text the event reader cannot read is returned unchanged, for urdf-rs to
/// report.
///
/// # Errors
/// [`ModelError::Invalid`] for a link with more than one `<inertial>`.
pub(crate) fn group_link_children<'a>(
    xml: &'a str,
    source: &str,
) -> Result<Cow<'a, str>, ModelError> {
    let mut reader = Reader::from_str(xml);
    let mut out = String::new();
    let mut copied = 0;
    let mut changed = false;
    let mut depth = 0usize;
    let mut link: Option<LinkScan> = None;
    loop {
        let before = offset(&reader);
        let Ok(event) = reader.read_event() else {
            return Ok(Cow::Borrowed(xml));
        };
        let here = offset(&reader);
        match event {
            Event::Start(e) => {
                if depth == 1 && e.local_name().as_ref() == b"link" {
                    link = Some(LinkScan {
                        name: name_attribute(&e),
                        children: Vec::new(),
                        open: None,
                        last: here,
                    });
                } else if depth == 2 {
                    if let Some(l) = &mut link {
                        l.open = Some((group_of(&e), l.last, before));
                    }
                }
                depth += 1;
            }
            Event::Empty(e) if depth == 2 => {
                if let Some(l) = &mut link {
                    let lead = l.last;
                    l.push(group_of(&e), lead, before, here);
                }
            }
            Event::End(_) => {
                depth = depth.saturating_sub(1);
                if depth == 2 {
                    if let Some(l) = &mut link {
                        if let Some((group, lead, start)) = l.open.take() {
                            l.push(group, lead, start, here);
                        }
                    }
                } else if depth == 1 {
                    if let Some(l) = link.take() {
                        if let Some(text) = l.regrouped(xml, source)? {
                            let first = l.children[0].lead;
                            out.push_str(&xml[copied..first]);
                            out.push_str(&text);
                            copied = l.last;
                            changed = true;
                        }
                    }
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if !changed {
        return Ok(Cow::Borrowed(xml));
    }
    out.push_str(&xml[copied..]);
    Ok(Cow::Owned(out))
}

fn offset(reader: &Reader<&[u8]>) -> usize {
    usize::try_from(reader.buffer_position()).unwrap_or(usize::MAX)
}

/// The `name` attribute of a start tag, as written (empty when absent or
/// malformed).
fn name_attribute(e: &BytesStart<'_>) -> String {
    e.try_get_attribute("name")
        .ok()
        .flatten()
        .map(|a| String::from_utf8_lossy(&a.value).into_owned())
        .unwrap_or_default()
}

impl LinkScan {
    fn push(&mut self, group: Group, lead: usize, start: usize, end: usize) {
        self.children.push(Child {
            group,
            lead,
            start,
            end,
        });
        self.last = end;
    }

    /// The children (each with the text before it) in group order, or
    /// `None` when they already are in that order.
    fn regrouped(&self, xml: &str, source: &str) -> Result<Option<String>, ModelError> {
        let inertials: Vec<&Child> = self
            .children
            .iter()
            .filter(|c| c.group == Group::Inertial)
            .collect();
        if inertials.len() > 1 {
            let lines: Vec<String> = inertials
                .iter()
                .map(|c| line_of(xml, c.start).to_string())
                .collect();
            return Err(ModelError::invalid(
                source,
                format!("link '{}'", self.name),
                format!(
                    "{} <inertial> elements (lines {}); a link has at most one",
                    inertials.len(),
                    lines.join(", ")
                ),
            ));
        }
        if self.children.windows(2).all(|w| w[0].group <= w[1].group) {
            return Ok(None);
        }
        let mut sorted = self.children.clone();
        sorted.sort_by_key(|c| c.group); // stable: file order within a group
        Ok(Some(sorted.iter().map(|c| &xml[c.lead..c.end]).collect()))
    }
}

/// The 1-based line of a byte offset.
fn line_of(xml: &str, offset: usize) -> usize {
    xml.as_bytes()[..offset.min(xml.len())]
        .iter()
        .filter(|c| **c == b'\n')
        .count()
        + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn depth_error(xml: &str) -> Option<String> {
        check_depth(xml, 3, "t.urdf").err().map(|e| e.to_string())
    }

    #[test]
    fn depth_counts_elements_only() {
        assert_eq!(depth_error("<a><b><c/></b></a>"), None);
        assert_eq!(depth_error("<a><b><c></c></b></a>"), None);
        assert_eq!(
            depth_error("<a>\n<b>\n<c>\n<d></d></c></b></a>").as_deref(),
            Some("t.urdf: XML nested deeper than 3 levels (line 4)")
        );
        // markup that opens no element
        assert_eq!(
            depth_error(
                "<?xml version=\"1.0\"?>\n<!DOCTYPE a [ <!ENTITY x \"<b>\"> <!-- <c> --> ]>\n\
                 <a x=\"<b><c>\" y='>'><!-- <b><c><d> --><![CDATA[<b><c><d>]]><?pi <b><c><d>?><b><c/></b></a>"
            ),
            None
        );
        // closing tags of siblings do not accumulate
        assert_eq!(depth_error(&"<a></a>".repeat(100)), None);
        // unclosed garbage
        assert!(depth_error("<a><a><a><a>").is_some());
        assert!(depth_error("<a").is_none());
    }

    fn grouped(xml: &str) -> String {
        group_link_children(xml, "t.urdf").unwrap().into_owned()
    }

    #[test]
    fn grouping_moves_children_with_their_leading_text() {
        let xml = "<robot>\n<link name=\"a\">\n <visual>v1</visual>\n <inertial/>\n <!-- c --><visual>v2</visual>\n</link>\n<joint/>\n</robot>";
        assert_eq!(
            grouped(xml),
            "<robot>\n<link name=\"a\">\n <inertial/>\n <visual>v1</visual>\n <!-- c --><visual>v2</visual>\n</link>\n<joint/>\n</robot>"
        );
        let xml = "<robot><link name=\"a\"><collision/><inertial>i</inertial><collision>c2</collision><visual/></link><link name=\"b\"><inertial/><visual/></link><link name=\"c\"><x/><visual/></link></robot>";
        assert_eq!(
            grouped(xml),
            "<robot><link name=\"a\"><inertial>i</inertial><visual/><collision/><collision>c2</collision></link><link name=\"b\"><inertial/><visual/></link><link name=\"c\"><visual/><x/></link></robot>"
        );
    }

    #[test]
    fn grouping_keeps_ordered_or_unreadable_text() {
        for xml in [
            "<robot><link name=\"a\"><inertial/><visual/><visual/><collision/></link></robot>",
            "<robot><link name=\"a\"><visual/><inertial/>",
            "<robot><link name=\"a\"><visual/><inertial/></lnk></robot>",
            "<link><visual/><inertial/></link>",
            "",
        ] {
            assert!(matches!(
                group_link_children(xml, "t.urdf").unwrap(),
                Cow::Borrowed(_)
            ));
        }
    }

    #[test]
    fn two_inertials_are_an_error() {
        let xml =
            "<robot>\n<link name=\"a\">\n<inertial/>\n<visual/>\n<inertial/>\n</link></robot>";
        assert_eq!(
            group_link_children(xml, "t.urdf").unwrap_err().to_string(),
            "t.urdf: link 'a': 2 <inertial> elements (lines 3, 5); a link has at most one"
        );
    }
}
