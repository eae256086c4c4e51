//! Reading cdsp's own MCAP files back: metadata records, attachments and typed messages.

use crate::msgs::RosMessage;
use crate::CdrError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ReadError {
    #[error("cannot read {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path} is not a readable MCAP file: {source}")]
    Mcap { path: PathBuf, source: mcap::McapError },
    #[error("{path} has no summary section (was it written completely?)")]
    NoSummary { path: PathBuf },
    #[error("{path} has no metadata record named {name}; is it a file written by {writer}?")]
    MissingMetadata { path: PathBuf, name: String, writer: String },
    #[error("{path} has no attachment named {name}")]
    MissingAttachment { path: PathBuf, name: String },
    #[error("{path}: message on {topic} cannot be decoded: {source}")]
    Decode { path: PathBuf, topic: String, source: CdrError },
    #[error("{path}: topic {topic} has type {found}, expected {expected}")]
    WrongType { path: PathBuf, topic: String, found: String, expected: String },
}

/// An MCAP file held in memory, with its summary.
pub struct McapFile {
    path: PathBuf,
    data: Vec<u8>,
    summary: mcap::Summary,
}

impl McapFile {
    pub fn open(path: &Path) -> Result<Self, ReadError> {
        let data = std::fs::read(path).map_err(|source| ReadError::Io { path: path.into(), source })?;
        let summary = mcap::Summary::read(&data)
            .map_err(|source| ReadError::Mcap { path: path.into(), source })?
            .ok_or_else(|| ReadError::NoSummary { path: path.into() })?;
        Ok(Self { path: path.into(), data, summary })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn summary(&self) -> &mcap::Summary {
        &self.summary
    }

    /// The metadata record `name`; `writer` names the tool expected to have written it (for the error).
    pub fn metadata(&self, name: &str, writer: &str) -> Result<BTreeMap<String, String>, ReadError> {
        let index = self
            .summary
            .metadata_indexes
            .iter()
            .find(|m| m.name == name)
            .ok_or_else(|| ReadError::MissingMetadata { path: self.path.clone(), name: name.into(), writer: writer.into() })?;
        mcap::read::metadata(&self.data, index)
            .map(|m| m.metadata)
            .map_err(|source| ReadError::Mcap { path: self.path.clone(), source })
    }

    /// The bytes of the attachment `name`.
    pub fn attachment(&self, name: &str) -> Result<Vec<u8>, ReadError> {
        let index = self
            .summary
            .attachment_indexes
            .iter()
            .find(|a| a.name == name)
            .ok_or_else(|| ReadError::MissingAttachment { path: self.path.clone(), name: name.into() })?;
        mcap::read::attachment(&self.data, index)
            .map(|a| a.data.into_owned())
            .map_err(|source| ReadError::Mcap { path: self.path.clone(), source })
    }

    /// Topics and their schema names, sorted by topic.
    pub fn topics(&self) -> BTreeMap<String, String> {
        self.summary
            .channels
            .values()
            .map(|c| (c.topic.clone(), c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default()))
            .collect()
    }

    /// Calls `f(topic, log_time, data)` for every message in file order.
    pub fn for_each_message(&self, mut f: impl FnMut(&str, u64, &[u8]) -> Result<(), ReadError>) -> Result<(), ReadError> {
        let stream = mcap::MessageStream::new(&self.data).map_err(|source| ReadError::Mcap { path: self.path.clone(), source })?;
        for message in stream {
            let m = message.map_err(|source| ReadError::Mcap { path: self.path.clone(), source })?;
            f(&m.channel.topic, m.log_time, &m.data)?;
        }
        Ok(())
    }

    /// Checks that `topic` exists and carries messages of type `M`.
    pub fn expect_type<M: RosMessage>(&self, topic: &str) -> Result<(), ReadError> {
        let found = self.topics().remove(topic).unwrap_or_default();
        if found != M::TYPE_NAME {
            return Err(ReadError::WrongType { path: self.path.clone(), topic: topic.into(), found, expected: M::TYPE_NAME.into() });
        }
        Ok(())
    }

    /// Decodes the CDR message `data` received on `topic`.
    pub fn decode<M: RosMessage>(&self, topic: &str, data: &[u8]) -> Result<M, ReadError> {
        M::from_cdr(data).map_err(|source| ReadError::Decode { path: self.path.clone(), topic: topic.into(), source })
    }
}
