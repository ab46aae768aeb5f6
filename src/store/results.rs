//! The inverse-design result cache: answers by their job's canonical JSON and model version.

use super::{NOW, Store, StoreError};

/// The cache key of a job: the model version, a newline, the job's canonical JSON.
pub fn result_key(model_version: &str, canonical_job: &str) -> String {
    format!("{model_version}\n{canonical_job}")
}

impl Store {
    /// The stored answer to a job, as its JSON document.
    pub async fn cached_result(&self, key: &str) -> Result<Option<String>, StoreError> {
        Ok(sqlx::query_scalar("SELECT result FROM inverse_results WHERE key = ?")
            .bind(key)
            .fetch_optional(&self.pool)
            .await?)
    }

    /// Keeps an answer; an answer already kept for the key stays (they are equal but for time).
    pub async fn store_result(&self, key: &str, model_version: &str, result_json: &str) -> Result<(), StoreError> {
        let sql = format!(
            "INSERT INTO inverse_results (key, model_version, result, created_at) VALUES (?, ?, ?, {NOW}) ON CONFLICT (key) DO NOTHING"
        );
        sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(key)
            .bind(model_version)
            .bind(result_json)
            .execute(&self.pool)
            .await?;
        Ok(())
    }
}
