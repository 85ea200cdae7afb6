"""Learned-policy architectures (import requires the ``rl`` extra: torch and stable-baselines3)."""

from siege_mj.policies.attention_sac import AttentionCritic, AttentionSACPolicy, PaperActor
from siege_mj.policies.entity_attention import EntityAttentionCritic, EntityAttentionSACPolicy

__all__ = [
    "AttentionCritic",
    "AttentionSACPolicy",
    "EntityAttentionCritic",
    "EntityAttentionSACPolicy",
    "PaperActor",
]
