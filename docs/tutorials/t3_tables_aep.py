# %% [markdown]
# # t3_tables_aep

# %%
print(1)
