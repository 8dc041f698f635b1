# %% [markdown]
# # t1_model

# %%
print(1)
